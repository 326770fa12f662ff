//! The Co-Simulation stepper: fmi2DoStep integrates the model's continuous equations from the
//! communication point tc to tc + h with the inputs held, by Dormand-Prince 5(4) with error
//! control (`integrator`), landing on tc + h exactly.

use super::instance::{Instance, Status, TIME_MATCH_TOLERANCE};
use super::state::{Func, State};
use crate::integrator::{OdeSystem, Tolerance};
use crate::model::Model;

/// The model's f(x, u) as the integrator sees it.
struct Equations<'a>(&'a dyn Model);

impl OdeSystem for Equations<'_> {
    fn dim(&self) -> usize {
        self.0.interface().states.len()
    }

    #[inline]
    fn rhs(&self, y: &[f64], dy: &mut [f64]) {
        self.0.derivatives(y, dy)
    }
}

impl Instance {
    pub fn do_step(&mut self, tc: f64, h: f64) -> Status {
        let f = Func::DoStep;
        let time = self.clock.time;
        if !(h.is_finite() && h > 0.0) {
            return self.fail(
                f,
                &format!("communicationStepSize = {h} must be finite and > 0"),
            );
        }
        if !tc.is_finite() || (tc - time).abs() > TIME_MATCH_TOLERANCE * time.abs().max(1.0) {
            return self.fail(
                f,
                &format!("currentCommunicationPoint = {tc} is not the FMU's time {time} (4.2.2: tc must match the state)"),
            );
        }
        let end = tc + h;
        // Found by the fuzzer: tc = h = f64::MAX made the end time infinite.
        if !(end.is_finite() && end > tc) {
            return self.fail(
                f,
                &format!("the step from tc = {tc} by h = {h} does not end at a finite later time"),
            );
        }
        if let Some(stop) = self.clock.stop_time {
            if end > stop + TIME_MATCH_TOLERANCE * stop.abs().max(1.0) {
                return self.fail(
                    f,
                    &format!("the step to {end} passes stopTime = {stop} (2.1.6: an error)"),
                );
            }
        }
        if self.x.is_empty() {
            // Nothing to integrate (the controller): its outputs follow the inputs.
            self.clock.time = end;
            self.clock.last_successful_time = end;
            return Status::Ok;
        }
        let tolerance = Tolerance::from_rtol(self.clock.tolerance);
        let equations = Equations(self.model.as_ref());
        match self
            .solver
            .advance(&equations, &mut self.x, tc, end, tolerance)
        {
            Ok(()) => {
                // Assigned, not accumulated: the master's tc is the time.
                self.clock.time = end;
                self.clock.last_successful_time = end;
                self.check_validity(f)
            }
            Err(stopped) => {
                let reached = stopped.reached();
                self.clock.time = reached;
                self.clock.last_successful_time = reached;
                self.state = State::StepFailed;
                let mut why = format!("the last fmi2DoStep, from t = {tc} by h = {h}, stopped at t = {reached}: {stopped}");
                if let Some(outside) = self.model.outside_validity(reached, &self.x) {
                    why.push_str(&format!(
                        "; the state reached is outside the model's validity: {outside}"
                    ));
                }
                // At any logging setting: without it an importer sees only the refusals that follow.
                self.report(Status::Discard, &format!("fmi2DoStep: {why}"));
                self.stopped = Some(why);
                Status::Discard
            }
        }
    }

    pub fn last_successful_time(&self) -> f64 {
        self.clock.last_successful_time
    }
}
