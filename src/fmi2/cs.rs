//! The Co-Simulation stepper: fmi2DoStep integrates the model's continuous equations from the
//! communication point tc to tc + h with the inputs held, by Dormand-Prince 5(4) with error
//! control (`integrator`; a cheaper 3(2) pair where the span is far below the step the error
//! allows), landing on tc + h exactly. The argument checks and the equations' adapter are shared
//! with the FMI 3.0 layer (`crate::cosim`).

use super::instance::{Instance, Status};
use super::state::{Func, State};
use crate::cosim::{step_end, Equations};
use crate::integrator::Tolerance;

impl Instance {
    pub fn do_step(&mut self, tc: f64, h: f64) -> Status {
        let f = Func::DoStep;
        let end = match step_end(tc, h, self.clock.time, self.clock.stop_time) {
            Ok(end) => end,
            Err(why) => return self.fail(f, &why),
        };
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
