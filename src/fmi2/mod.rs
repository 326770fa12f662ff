//! The FMI 2.0 layer, shared by every model of the library: the state machines as data
//! (`state`), one safe instance (`instance`: its variables, Model Exchange, the Co-Simulation
//! stepper, directional derivatives and FMU states, one file each), and the C boundary
//! (`exports`), the only module with `unsafe` code.

#[allow(unsafe_code)]
pub mod exports;
pub mod instance;
pub mod state;
