//! The Co-Simulation step (FMI 3.0 4.2): fmi3DoStep integrates the model from the
//! communication point tc to tc + h with the inputs held, by the stepper the FMI 2.0 layer uses
//! (Dormand-Prince 5(4) with error control, landing on tc + h exactly). No events, no early
//! return: eventHandlingNeeded, terminateSimulation and earlyReturn are always false.

use super::{Instance, Status};
use crate::fmi3::state::Func;
use crate::fmi_common::cosim::{step_end, Equations};
use crate::integrator::Tolerance;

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
        let tolerance = Tolerance::from_rtol(self.clock.tolerance);
        let core = &mut self.core;
        let equations = Equations(core.block.as_ref());
        match core
            .solver
            .advance(&equations, &mut core.x, tc, end, tolerance)
        {
            Ok(()) => {
                self.clock.time = end;
                self.clock.last_successful_time = end;
                result.last_successful_time = end;
                (self.check_validity(f), result)
            }
            Err(stopped) => {
                // 4.2.1: fmi3Discard with lastSuccessfulTime where the step stopped; the FMU
                // stays in Step Mode at that time.
                let reached = stopped.reached();
                self.clock.time = reached;
                self.clock.last_successful_time = reached;
                result.last_successful_time = reached;
                let mut why = format!(
                    "fmi3DoStep from t = {tc} by h = {h} stopped at t = {reached}: {stopped}"
                );
                let model = &self.core.block;
                let hard = model.hard_breaches(&self.core.x);
                if !hard.is_empty() {
                    let rules = model.validity_rules();
                    let each: Vec<String> = hard
                        .iter()
                        .map(|r| {
                            format!(
                                "{} ({})",
                                rules[r].name,
                                model.explain_breach(r, &self.core.x)
                            )
                        })
                        .collect();
                    why.push_str(&format!(
                        "; the state reached breaks the hard validity limit {}",
                        each.join("; ")
                    ));
                }
                self.log(Status::Discard, &why);
                (Status::Discard, result)
            }
        }
    }

    /// fmi3GetOutputDerivatives: maxOutputDerivativeOrder is 0, so no order is available.
    pub fn get_output_derivatives(&mut self, vrs: &[u32], orders: &[i32]) -> Status {
        let f = Func::GetOutputDerivatives;
        for &vr in vrs {
            if let Err(s) = self.variable(f, vr) {
                return s;
            }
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
