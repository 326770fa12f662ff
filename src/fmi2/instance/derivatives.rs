//! fmi2GetDirectionalDerivative (2.1.9), for Model Exchange and Co-Simulation alike: exact
//! products of the model's analytic Jacobians with a seed.

use super::{Instance, Role, Status};
use crate::fmi2::state::{Func, State};
use crate::interface::{BaseType, Causality};

impl Instance {
    /// fmi2GetDirectionalDerivative (2.1.9): dv_unknown = J dv_known, exact. Unknowns are the
    /// outputs (and locals) and, since ModelStructure has Derivatives, the state derivatives, in
    /// Co-Simulation's Step Mode as in Model Exchange (2.1.9 says so for both); knowns are the
    /// inputs, the continuous states and time (2.2.8; the equations do not depend on time); in
    /// Initialization Mode the inputs, the start values of the states and time.
    pub fn directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Status {
        let f = Func::GetDirectionalDerivative;
        // 2.1.9: Initialization Mode has its own knowns (inputs, exact parameters, time).
        let initializing = self.state == State::InitializationMode;
        if let Err(why) = self.block.prepare() {
            return self.fail(f, &format!("the equations cannot be evaluated: {why}"));
        }
        self.scratch.seed_x.fill(0.0);
        self.scratch.seed_u.fill(0.0);
        for (k, (&vr, &dv)) in knowns.iter().zip(dv_known).enumerate() {
            if knowns[..k].contains(&vr) {
                return self.fail(f, &format!("known value reference {vr} is listed twice"));
            }
            let slot = match self.slot(f, BaseType::Real, vr) {
                Ok(s) => s,
                Err(s) => return s,
            };
            let input = self.interface.inputs.iter().position(|&r| r == vr);
            let start = self.block.start_parameter(vr).filter(|_| initializing);
            match (slot.role, input, start) {
                (_, Some(i), _) => self.scratch.seed_u[i] = dv,
                (Role::State(i), None, _) if !initializing => self.scratch.seed_x[i] = dv,
                // In Initialization Mode x = x_start(parameters): a start parameter moves its state.
                (_, None, Some(i)) => self.scratch.seed_x[i] = dv,
                (Role::Independent, None, _) => {}
                _ => {
                    let allowed = if initializing {
                        "an input, a start value (theta_start, theta_dot_start) or time in Initialization Mode: other parameters' partial derivatives are not provided, and the states are unknowns there"
                    } else {
                        "a continuous state, an input or time"
                    };
                    return self.fail(f, &format!("known {} must be {allowed}", slot.var.name));
                }
            }
        }
        let wants_derivatives = unknowns.iter().any(|&vr| {
            self.slot_quiet(vr)
                .is_some_and(|role| matches!(role, Role::Derivative(_)))
        });
        if wants_derivatives {
            let s = &mut self.scratch;
            self.block
                .derivatives_directional(&self.x, &s.seed_x, &s.seed_u, &mut s.d_der);
        }
        for (&vr, out) in unknowns.iter().zip(dv_unknown.iter_mut()) {
            let slot = match self.slot(f, BaseType::Real, vr) {
                Ok(s) => s,
                Err(s) => return s,
            };
            let output = slot.var.causality == Causality::Output;
            let value = match slot.role {
                Role::Derivative(i) => Some(self.scratch.d_der[i]),
                Role::State(i) if output => Some(self.scratch.seed_x[i]),
                Role::Block if output || slot.var.causality == Causality::Local => {
                    let s = &self.scratch;
                    self.block
                        .output_directional(vr, &self.x, &s.seed_x, &s.seed_u)
                }
                _ => None,
            };
            match value {
                Some(v) => *out = v,
                None => {
                    let allowed = "a state derivative, an output or a local";
                    return self.fail(f, &format!("unknown {} must be {allowed}", slot.var.name));
                }
            }
        }
        // A huge state or seed can overflow the products: not a usable result.
        match unknowns
            .iter()
            .zip(dv_unknown.iter())
            .find(|(_, v)| !v.is_finite())
        {
            Some((&vr, &v)) => {
                let name = self
                    .interface
                    .find(BaseType::Real, vr)
                    .map_or("?", |v| v.name);
                self.out_of_range(f, &format!("the derivative of {name}"), v)
            }
            None => Status::Ok,
        }
    }
}
