//! The FMI 3.0 layer, beside `fmi2` and from the same models: one FMU per model for every
//! number of modes (the arrays' dimension is the structural parameter `n_modes`), Model
//! Exchange and Co-Simulation. The state machine as data (`state`), the variable table
//! (`interface`), one safe instance (`instance`: Model Exchange, the Co-Simulation step with the
//! stepper shared in `crate::fmi_common::cosim`, partial derivatives and dependencies, FMU
//! states, one file each), and the C boundary (`exports`), the only module with `unsafe` code.

#[allow(unsafe_code)]
pub mod exports;
pub mod instance;
pub mod interface;
pub mod state;
