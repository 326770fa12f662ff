//! What the FMI 2.0 and FMI 3.0 layers share, written once: the clock, the Co-Simulation
//! stepper (`cosim`), the graded validity rules as an FMI call meets them (`validity`), FMU
//! states by handle and their byte framing (`fmu_state`), and the pointer helpers of the two C
//! boundaries (`exports`, the only `unsafe` here). Each layer keeps what its standard says
//! differently: its state machine, its status type, its calls and their messages.

pub mod cosim;
#[allow(unsafe_code)]
pub mod exports;
pub mod fmu_state;
pub mod validity;

/// The time of an instance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clock {
    pub time: f64,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub tolerance: f64,
    /// Co-Simulation: where the last step ended, or stopped. Model Exchange: the time of the
    /// last completed integrator step or event, before which SetTime may not go.
    pub last_successful_time: f64,
}

impl Clock {
    pub fn new(default_tolerance: f64) -> Self {
        Clock {
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            tolerance: default_tolerance,
            last_successful_time: 0.0,
        }
    }
}
