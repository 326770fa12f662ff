//! Model Exchange (FMI 2.0 chapter 3): the importer's solver owns time and integration; the
//! instance answers f(x, u), g(x, u) and their exact directional derivatives. These models have
//! no events: no event indicators, no time events, and event iterations that end at once.

use super::{Instance, Status, TIME_MATCH_TOLERANCE};
use crate::fmi2::state::{Func, State};
use crate::fmi_common::validity::{hard_breach_message, refuse_derivatives};
use crate::interface::BaseType;

/// fmi2EventInfo (3.2.2), as the boundary fills it in.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EventInfo {
    pub new_discrete_states_needed: bool,
    pub terminate_simulation: bool,
    pub nominals_of_continuous_states_changed: bool,
    pub values_of_continuous_states_changed: bool,
    pub next_event_time_defined: bool,
    pub next_event_time: f64,
}

impl Instance {
    /// The vector length `nx` (or `ni`) an ME call passed, against the modelDescription's.
    fn check_length(&mut self, f: Func, what: &str, given: usize, expected: usize) -> bool {
        if given == expected {
            return true;
        }
        self.fail(
            f,
            &format!("{what} = {given}, the modelDescription declares {expected}"),
        );
        false
    }

    pub fn enter_event_mode(&mut self) -> Status {
        self.clock.last_successful_time = self.clock.time;
        self.state = State::EventMode;
        Status::Ok
    }

    /// Nothing discrete ever changes: the event iteration ends at the first call.
    pub fn new_discrete_states(&mut self, info: &mut EventInfo) -> Status {
        *info = EventInfo::default();
        Status::Ok
    }

    pub fn enter_continuous_time_mode(&mut self) -> Status {
        self.state = State::ContinuousTimeMode;
        Status::Ok
    }

    /// (status, enterEventMode, terminateSimulation). Marks the time before which fmi2SetTime
    /// may no longer go (3.2.2). A state past a hard validity limit asks the importer to end the
    /// simulation (terminateSimulation, 3.2.2), logged at any setting with logger status
    /// fmi2Discard: 2.1.3 does not let this function return fmi2Discard, and fmi2GetDerivatives
    /// refuses the state with it. Soft breaches are logged and the call is fmi2OK.
    pub fn completed_integrator_step(&mut self) -> (Status, bool, bool) {
        let f = Func::CompletedIntegratorStep;
        self.clock.last_successful_time = self.clock.time;
        if let Some(breach) = hard_breach_message(self.block.as_ref(), &self.x) {
            let t = self.clock.time;
            self.report(
                Status::Discard,
                &format!("{}: at t = {t} the state breaks {breach}; terminateSimulation is set: the simulation cannot go on from this state", f.name()),
            );
            return (Status::Ok, false, true);
        }
        self.record_validity(f);
        (Status::Ok, false, false)
    }

    pub fn set_time(&mut self, t: f64) -> Status {
        let f = Func::SetTime;
        let floor = self.clock.last_successful_time;
        if !t.is_finite() {
            return self.fail(f, &format!("time = {t} must be finite"));
        }
        // The same allowance as fmi2DoStep's tc: a master that sums its steps lands a rounding
        // error away from the time it marked.
        // 2.1.6 makes computing past a defined stopTime an error; fmpy's CVode (and variable-step
        // solvers generally) step past the stop time and interpolate back, so refusing it takes
        // the FMU out of the most used importer. The equations hold past it: say so, go on.
        if let Some(stop) = self.clock.stop_time {
            if t > stop + TIME_MATCH_TOLERANCE * stop.abs().max(1.0) {
                self.log(
                    Status::Warning,
                    &format!("{}: time = {t} is past stopTime = {stop}; evaluated all the same (a solver's step beyond the end)", f.name()),
                );
            }
        }
        if t < floor - TIME_MATCH_TOLERANCE * floor.abs().max(1.0) {
            return self.fail(
                f,
                &format!("time = {t} goes back before the last completed integrator step or event at {floor} (3.2.2 forbids it)"),
            );
        }
        self.clock.time = t;
        Status::Ok
    }

    /// A vector with a NaN or an infinity is refused with fmi2Discard (3.2.2: the solver may
    /// retry with a smaller step) and sets nothing.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> Status {
        let f = Func::SetContinuousStates;
        if !self.check_length(f, "nx", x.len(), self.x.len()) {
            return Status::Error;
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            let name = self.state_name(i);
            self.log(
                Status::Discard,
                &format!(
                    "{}: {name} = {} must be finite; the states are unchanged",
                    f.name(),
                    x[i]
                ),
            );
            return Status::Discard;
        }
        self.x.copy_from_slice(x);
        Status::Ok
    }

    fn state_name(&self, i: usize) -> &'static str {
        let vr = self.interface.states[i];
        self.interface
            .find(BaseType::Real, vr)
            .map_or("?", |v| v.name)
    }

    pub fn get_continuous_states(&mut self, out: &mut [f64]) -> Status {
        if !self.check_length(Func::GetContinuousStates, "nx", out.len(), self.x.len()) {
            return Status::Error;
        }
        out.copy_from_slice(&self.x);
        Status::Ok
    }

    pub fn get_nominals(&mut self, out: &mut [f64]) -> Status {
        let f = Func::GetNominalsOfContinuousStates;
        if !self.check_length(f, "nx", out.len(), self.x.len()) {
            return Status::Error;
        }
        out.copy_from_slice(self.interface.nominals);
        Status::Ok
    }

    /// Non-finite derivatives (the state has left the model's range) are fmi2Discard: the
    /// solver may retry from an earlier state.
    pub fn get_derivatives(&mut self, out: &mut [f64]) -> Status {
        let f = Func::GetDerivatives;
        if !self.check_length(f, "nx", out.len(), self.x.len()) {
            return Status::Error;
        }
        if let Err(s) = self.evaluate_derivatives(f) {
            return s;
        }
        out.copy_from_slice(&self.scratch.dx);
        // 3.2.2 allows fmi2Discard here: a solver retries with a smaller step, or stops.
        let refusal = refuse_derivatives(self.block.as_ref(), &self.x, &mut self.discarded);
        if let Some(first) = refusal {
            if let Some(breach) = first {
                let t = self.clock.time;
                self.report(
                    Status::Discard,
                    &format!("{}: at t = {t} the state breaks {breach}; the derivatives are not usable (a solver may retry with a smaller step)", f.name()),
                );
            }
            return Status::Discard;
        }
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            let name = self.state_name(i);
            let t = self.clock.time;
            self.log(
                Status::Discard,
                &format!("{}: the derivative of {name} is {} at t = {t}: the state is outside the range the equations can be evaluated in", f.name(), out[i]),
            );
            return Status::Discard;
        }
        Status::Ok
    }

    pub fn get_event_indicators(&mut self, out: &[f64]) -> Status {
        let ok = self.check_length(Func::GetEventIndicators, "ni", out.len(), 0);
        if ok {
            Status::Ok
        } else {
            Status::Error
        }
    }
}
