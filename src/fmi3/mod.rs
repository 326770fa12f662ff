//! The FMI 3.0 layer, beside `fmi2` and from the same models: one FMU per model for every
//! number of modes (the arrays' dimension is the structural parameter `n_modes`), Model
//! Exchange and Co-Simulation. The state machine (`state`), one safe instance (`instance`) with
//! Model Exchange (`me`), the Co-Simulation step (`cs`, the stepper shared in `crate::cosim`),
//! partial derivatives and dependencies (`derivatives`), FMU states (`fmu_state`), and the C
//! boundary (`exports`), the only module with `unsafe` code.

pub mod cs;
pub mod derivatives;
#[allow(unsafe_code)]
pub mod exports;
pub mod fmu_state;
pub mod instance;
pub mod interface;
pub mod me;
pub mod state;
