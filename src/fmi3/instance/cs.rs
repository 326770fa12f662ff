//! The Co-Simulation step (FMI 3.0 4.2): fmi3DoStep integrates the model from the
//! communication point tc to tc + h with the inputs held, by the stepper the FMI 2.0 layer uses
//! (`fmi_common::cosim`: Dormand-Prince 5(4) with error control, landing on tc + h exactly).
//! No events, no early return: eventHandlingNeeded and earlyReturn are always false;
//! terminateSimulation is true only for a step refused at a hard validity limit. With an
//! intermediate update callback, the importer hears the end time of each accepted internal step
//! (Intermediate Update Mode, 4.2.2), and may neither get nor set a variable in it.

use super::{Instance, Status};
use crate::fmi3::state::{Func, VType};
use crate::fmi_common::cosim::{step_end, step_observed, Outcome};
use crate::fmi_common::validity::soft_names;

/// fmi3DoStep's results besides the status.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepResult {
    pub event_handling_needed: bool,
    pub terminate_simulation: bool,
    pub early_return: bool,
    pub last_successful_time: f64,
}

impl Instance {
    pub fn do_step(&mut self, tc: f64, h: f64) -> (Status, StepResult) {
        let f = Func::DoStep;
        let mut result = StepResult {
            last_successful_time: self.clock.time,
            ..StepResult::default()
        };
        let end = match step_end(tc, h, self.clock.time, self.clock.stop_time) {
            Ok(end) => end,
            Err(why) => return (self.fail(f, &why), result),
        };
        if self.core.x.is_empty() {
            // Nothing to integrate (the controller): its outputs follow the inputs.
            self.clock.time = end;
            self.clock.last_successful_time = end;
            result.last_successful_time = end;
            return (Status::Ok, result);
        }
        let core = &mut self.core;
        let update = self.intermediate_update.as_deref();
        let finished_until = &mut self.finished_until;
        // 4.2.2: the callback at each accepted internal step, never at a time before one
        // already given (a refused step taken again repeats times).
        let mut accepted = |t: f64| {
            if let Some(update) = update {
                if t > *finished_until {
                    *finished_until = t;
                    update(t);
                }
            }
        };
        let outcome = step_observed(
            core.block.as_ref(),
            &mut core.solver,
            &mut core.x,
            &mut core.x_start,
            (tc, end),
            self.clock.tolerance,
            &mut accepted,
        );
        match outcome {
            Outcome::Accepted => {
                self.clock.time = end;
                self.clock.last_successful_time = end;
                result.last_successful_time = end;
                self.record_validity(f);
                (Status::Ok, result)
            }
            // 4.2.1 (fmi3DoStep): fmi3Discard leaves the FMU in the state it was in before the
            // call, so the FMU stays at tc (lastSuccessfulTime = tc) and the computation may
            // continue from there (a smaller step, an FMU state set back); earlyReturn must not
            // signal a step that failed, and terminateSimulation asks the importer to stop, as
            // fmi2Terminated does in the FMI 2.0 layer.
            Outcome::Refused(breach) => {
                result.terminate_simulation = true;
                self.log(
                    Status::Discard,
                    &format!("{}: the step from t = {tc} by h = {h} is refused: at t = {end} the state breaks {breach}; the FMU stays at t = {tc}", f.name()),
                );
                (Status::Discard, result)
            }
            Outcome::Stopped {
                reached,
                why,
                breach,
            } => {
                // fmi3Discard with lastSuccessfulTime where the step stopped; the FMU stays in
                // Step Mode at that time.
                self.clock.time = reached;
                self.clock.last_successful_time = reached;
                result.last_successful_time = reached;
                let mut why =
                    format!("fmi3DoStep from t = {tc} by h = {h} stopped at t = {reached}: {why}");
                if let Some(breach) = breach {
                    why.push_str(&format!("; the state reached breaks {breach}"));
                } else if let Some(names) = soft_names(self.core.block.as_ref(), self.breached) {
                    why.push_str(&format!(
                        "; the state was in the soft validity breaches {names} since they were reported"
                    ));
                }
                self.log(Status::Discard, &why);
                (Status::Discard, result)
            }
        }
    }

    /// fmi3GetOutputDerivatives: maxOutputDerivativeOrder is 0, so no order is available. The
    /// references and nValues are checked first, as for fmi3GetFloat64 (nValues is the number of
    /// values they hold), so that a call the FMU answers with fmi3OK has nothing to write.
    pub fn get_output_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        n_values: usize,
    ) -> Status {
        let f = Func::GetOutputDerivatives;
        for &vr in vrs {
            if let Err(s) = self.variable(f, vr) {
                return s;
            }
        }
        if let Err(s) = self.check_count(f, VType::Float64, vrs, n_values) {
            return s;
        }
        match orders.first() {
            None => Status::Ok,
            Some(o) => self.fail(
                f,
                &format!("order {o} is above maxOutputDerivativeOrder = 0 of the modelDescription"),
            ),
        }
    }
}
