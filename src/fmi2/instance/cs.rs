//! The Co-Simulation stepper: fmi2DoStep integrates the model's continuous equations from the
//! communication point tc to tc + h with the inputs held, by Dormand-Prince 5(4) with error
//! control (`integrator`; a cheaper 3(2) pair where the span is far below the step the error
//! allows), landing on tc + h exactly. The argument checks and the equations' adapter are shared
//! with the FMI 3.0 layer (`crate::cosim`).

use super::{Instance, Status};
use crate::cosim::{step_end, Equations};
use crate::fmi2::state::{Func, State};
use crate::integrator::Tolerance;

impl Instance {
    pub fn do_step(&mut self, tc: f64, h: f64) -> Status {
        let f = Func::DoStep;
        let time = self.clock.time;
        let end = match step_end(tc, h, time, self.clock.stop_time) {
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
        self.scratch.x_start.copy_from_slice(&self.x);
        let h_start = self.solver.h_next;
        let equations = Equations(self.block.as_ref());
        match self
            .solver
            .advance(&equations, &mut self.x, tc, end, tolerance)
        {
            Ok(()) => {
                if let Some(breach) = self.hard_breach_message(&self.x) {
                    // Refused: the FMU goes back to tc, a state it can go on from (after
                    // fmi2SetFMUstate or fmi2Reset), and says where it stands.
                    self.x.copy_from_slice(&self.scratch.x_start);
                    self.solver.h_next = h_start;
                    self.clock.time = time;
                    self.clock.last_successful_time = time;
                    return self.step_failed(format!(
                        "the step from t = {tc} by h = {h} is refused: at t = {end} the state breaks {breach}; the FMU stays at t = {time}"
                    ));
                }
                // Assigned, not accumulated: the master's tc is the time.
                self.clock.time = end;
                self.clock.last_successful_time = end;
                self.record_validity(f);
                Status::Ok
            }
            Err(stopped) => {
                let reached = stopped.reached();
                self.clock.time = reached;
                self.clock.last_successful_time = reached;
                let mut why = format!("the last fmi2DoStep, from t = {tc} by h = {h}, stopped at t = {reached}: {stopped}");
                // An exploding state fails the integrator before it passes a limit: say which
                // breaches it was in.
                if let Some(breach) = self.hard_breach_message(&self.x) {
                    why.push_str(&format!("; the state reached breaks {breach}"));
                } else if !self.breached.is_empty() {
                    let rules = self.block.validity_rules();
                    let names: Vec<&str> = self.breached.iter().map(|r| rules[r].name).collect();
                    why.push_str(&format!(
                        "; the state was in the soft validity breaches {} since they were reported",
                        names.join(", ")
                    ));
                }
                self.step_failed(why)
            }
        }
    }

    /// fmi2Discard, logged at any setting (without it an importer sees only the refusals that
    /// follow), and every later refusal names why.
    fn step_failed(&mut self, why: String) -> Status {
        self.state = State::StepFailed;
        self.report(Status::Discard, &format!("fmi2DoStep: {why}"));
        self.stopped = Some(why);
        Status::Discard
    }

    pub fn last_successful_time(&self) -> f64 {
        self.clock.last_successful_time
    }
}
