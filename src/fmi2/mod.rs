//! The FMI 2.0 layer, shared by every model of the library: the state machines (`state`), one
//! safe instance (`instance`) with its Model Exchange functions (`me`), its Co-Simulation
//! stepper (`cs`) and its FMU states (`fmu_state`), and the C boundary (`exports`), the only
//! module with `unsafe` code.

pub mod cs;
#[allow(unsafe_code)]
pub mod exports;
pub mod fmu_state;
pub mod instance;
pub mod me;
pub mod state;
