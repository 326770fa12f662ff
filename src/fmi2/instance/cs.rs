//! fmi2DoStep (4.2.2): the stepper shared with the FMI 3.0 layer (`fmi_common::cosim`), the
//! FMI 2.0 state machine and messages around it.

use super::{Instance, Status};
use crate::fmi2::state::{Func, State};
use crate::fmi_common::cosim::{step, step_end, Outcome};
use crate::fmi_common::validity::soft_names;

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
        let outcome = step(
            self.block.as_ref(),
            &mut self.solver,
            &mut self.x,
            &mut self.scratch.x_start,
            (tc, end),
            self.clock.tolerance,
        );
        match outcome {
            Outcome::Accepted => {
                // Assigned, not accumulated: the master's tc is the time.
                self.clock.time = end;
                self.clock.last_successful_time = end;
                self.record_validity(f);
                Status::Ok
            }
            // Refused: the FMU is back at tc, a state it can go on from (after
            // fmi2SetFMUstate or fmi2Reset), and says where it stands.
            Outcome::Refused(breach) => self.step_failed(format!(
                "the step from t = {tc} by h = {h} is refused: at t = {end} the state breaks {breach}; the FMU stays at t = {time}"
            )),
            Outcome::Stopped {
                reached,
                why,
                breach,
            } => {
                self.clock.time = reached;
                self.clock.last_successful_time = reached;
                let mut why = format!("the last fmi2DoStep, from t = {tc} by h = {h}, stopped at t = {reached}: {why}");
                if let Some(breach) = breach {
                    why.push_str(&format!("; the state reached breaks {breach}"));
                } else if let Some(names) = soft_names(self.block.as_ref(), self.breached) {
                    why.push_str(&format!(
                        "; the state was in the soft validity breaches {names} since they were reported"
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
