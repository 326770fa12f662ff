//! The FMI 2.0 co-simulation layer, shared by every model of the library: the state machine
//! (`state`), one safe instance (`instance`), and the C boundary (`exports`).

pub mod exports;
pub mod instance;
pub mod state;
