//! Model Exchange (FMI 3.0 chapter 3): the importer's solver owns time and integration; the
//! instance answers f(x, u), g(x, u) and their exact derivatives. No event indicators, no time
//! events: event iterations end at once. The number of states follows n_modes (2 + 2 N).

use super::{Instance, Status};
use crate::fmi3::state::Func;
use crate::fmi_common::cosim::TIME_MATCH_TOLERANCE;
use crate::fmi_common::validity::{hard_breach_message, refuse_derivatives};

/// fmi3UpdateDiscreteStates' results.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DiscreteUpdate {
    pub discrete_states_need_update: bool,
    pub terminate_simulation: bool,
    pub nominals_of_continuous_states_changed: bool,
    pub values_of_continuous_states_changed: bool,
    pub next_event_time_defined: bool,
    pub next_event_time: f64,
}

impl Instance {
    fn check_length(&mut self, f: Func, what: &str, given: usize, expected: usize) -> bool {
        if given == expected {
            return true;
        }
        self.fail(
            f,
            &format!("{what} = {given}, the FMU has {expected} for n_modes = {} (fmi3GetNumberOf... gives it)", self.core.n),
        );
        false
    }

    pub fn number_of_continuous_states(&self) -> usize {
        self.core.x.len()
    }

    /// Nothing discrete ever changes.
    pub fn update_discrete_states(&mut self) -> (Status, DiscreteUpdate) {
        (Status::Ok, DiscreteUpdate::default())
    }

    pub fn enter_continuous_time_mode(&mut self) -> Status {
        self.state = crate::fmi3::state::State::ContinuousTimeMode;
        Status::Ok
    }

    /// (status, enterEventMode, terminateSimulation). Marks the time before which fmi3SetTime
    /// may no longer go. A state past a hard validity limit asks the importer to stop
    /// (terminateSimulation, 3.2.1), logged with status fmi3Discard naming the rule; the call is
    /// fmi3OK, because fmi3Discard would mean the step was not accepted, and
    /// fmi3GetContinuousStateDerivatives refuses such a state with fmi3Discard already. Soft
    /// breaches are logged and the call is fmi3OK.
    pub fn completed_integrator_step(&mut self) -> (Status, bool, bool) {
        let f = Func::CompletedIntegratorStep;
        self.clock.last_successful_time = self.clock.time;
        if let Some(breach) = hard_breach_message(self.core.block.as_ref(), &self.core.x) {
            let t = self.clock.time;
            self.log(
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
        if let Some(stop) = self.clock.stop_time {
            if t > stop + TIME_MATCH_TOLERANCE * stop.abs().max(1.0) {
                // A variable-step solver steps past the end and interpolates back; the
                // equations hold there.
                self.log(Status::Warning, &format!("{}: time = {t} is past stopTime = {stop}; evaluated all the same (a solver's step beyond the end)", f.name()));
            }
        }
        if t < floor - TIME_MATCH_TOLERANCE * floor.abs().max(1.0) {
            return self.fail(f, &format!("time = {t} goes back before the last completed integrator step or event at {floor}"));
        }
        self.clock.time = t;
        Status::Ok
    }

    /// A vector with a NaN or an infinity is fmi3Discard and sets nothing.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> Status {
        let f = Func::SetContinuousStates;
        if !self.check_length(f, "nContinuousStates", x.len(), self.core.x.len()) {
            return Status::Error;
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            self.log(
                Status::Discard,
                &format!(
                    "{}: continuous state {i} = {} must be finite; the states are unchanged",
                    f.name(),
                    x[i]
                ),
            );
            return Status::Discard;
        }
        self.core.x.copy_from_slice(x);
        Status::Ok
    }

    pub fn get_continuous_states(&mut self, out: &mut [f64]) -> Status {
        if !self.check_length(
            Func::GetContinuousStates,
            "nContinuousStates",
            out.len(),
            self.core.x.len(),
        ) {
            return Status::Error;
        }
        out.copy_from_slice(&self.core.x);
        Status::Ok
    }

    pub fn get_nominals(&mut self, out: &mut [f64]) -> Status {
        let f = Func::GetNominalsOfContinuousStates;
        if !self.check_length(f, "nContinuousStates", out.len(), self.core.x.len()) {
            return Status::Error;
        }
        out.copy_from_slice(self.core.variant.nominals);
        Status::Ok
    }

    pub fn get_derivatives(&mut self, out: &mut [f64]) -> Status {
        let f = Func::GetContinuousStateDerivatives;
        if !self.check_length(f, "nContinuousStates", out.len(), self.core.x.len()) {
            return Status::Error;
        }
        if let Err(s) = self.evaluate_derivatives(f) {
            return s;
        }
        out.copy_from_slice(&self.core.dx);
        // 3.2.1: fmi3Discard when the derivatives cannot be computed; a solver retries with a
        // smaller step, or stops.
        let core = &self.core;
        let refusal = refuse_derivatives(core.block.as_ref(), &core.x, &mut self.discarded);
        if let Some(first) = refusal {
            if let Some(breach) = first {
                let t = self.clock.time;
                self.log(
                    Status::Discard,
                    &format!("{}: at t = {t} the state breaks {breach}; the derivatives are not usable (a solver may retry with a smaller step)", f.name()),
                );
            }
            return Status::Discard;
        }
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            let t = self.clock.time;
            self.log(Status::Discard, &format!("{}: the derivative of state {i} is {} at t = {t}: the state is outside the range the equations can be evaluated in", f.name(), out[i]));
            return Status::Discard;
        }
        Status::Ok
    }

    pub fn get_event_indicators(&mut self, out: &[f64]) -> Status {
        let f = Func::GetEventIndicators;
        if !self.check_length(f, "nEventIndicators", out.len(), 0) {
            return Status::Error;
        }
        Status::Ok
    }
}
