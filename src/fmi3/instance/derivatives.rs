//! Partial derivatives (FMI 3.0 2.2.11) and the variable dependencies they rest on.
//!
//! fmi3GetDirectionalDerivative gives J v, fmi3GetAdjointDerivative v' J, J the analytic
//! Jacobian of the unknowns (state derivatives, outputs; the InitialUnknowns in Initialization
//! Mode) with respect to the knowns (continuous states and Float64 inputs; in Initialization
//! Mode also the parameters a state starts from). Both come from the model's exact directional
//! derivatives: the adjoint is the transpose product, one column of J per known element,
//! never a finite difference.

use super::{Instance, Role, Status};
use crate::fmi3::interface::Fmi3Causality;
use crate::fmi3::state::{Func, State};

/// fmi3DependencyKind `fmi3Dependent`: ModelStructure states no finer kind.
pub const DEPENDENT: i32 = 5;

/// One row of fmi3GetVariableDependencies: (element of the dependent, independent's value
/// reference, its element, kind). Element indices from 1; 0 for a scalar.
pub type Dependency = (usize, u32, usize, i32);

impl Instance {
    /// Puts the seed of the knowns into (seed_x, seed_u).
    fn seed(&mut self, f: Func, knowns: &[u32], seed: &[f64]) -> Result<(), Status> {
        let core = &mut self.core;
        core.seed_x.iter_mut().for_each(|v| *v = 0.0);
        core.seed_u.iter_mut().for_each(|v| *v = 0.0);
        let mut i = 0;
        for &vr in knowns {
            let (k, v) = self.variable(f, vr)?;
            for e in 0..self.core.elements[k].len() {
                let evr = self.core.elements[k][e];
                let core = &mut self.core;
                let input = core.variant.inputs.iter().position(|&r| r == evr);
                let start = match self.state {
                    State::InitializationMode => core.block.start_parameter(evr),
                    _ => None,
                };
                match (core.roles[k][e], input, start) {
                    (Role::State(j), _, _) => core.seed_x[j] += seed[i],
                    (_, Some(p), _) => core.seed_u[p] += seed[i],
                    (_, _, Some(j)) => core.seed_x[j] += seed[i],
                    _ => {
                        let rule = match self.state {
                            State::InitializationMode => "a continuous state, a Float64 input or a parameter a state starts from",
                            _ => "a continuous state or a Float64 input",
                        };
                        return Err(self.fail(f, &format!("{} is not a known of the partial derivatives in {}: a known is {rule} (2.2.11, ModelStructure dependencies)", v.name, self.state.name())));
                    }
                }
                i += 1;
            }
        }
        Ok(())
    }

    fn elements_of(&mut self, f: Func, vrs: &[u32]) -> Result<usize, Status> {
        let mut total = 0;
        for &vr in vrs {
            let (k, _) = self.variable(f, vr)?;
            total += self.size(k);
        }
        Ok(total)
    }

    /// J seed into `out`, both serialized as the references' elements.
    fn jacobian_product(
        &mut self,
        f: Func,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<(), Status> {
        self.seed(f, knowns, seed)?;
        let core = &mut self.core;
        core.block
            .derivatives_directional(&core.x, &core.seed_x, &core.seed_u, &mut core.d_der);
        let mut i = 0;
        for &vr in unknowns {
            let (k, v) = self.variable(f, vr)?;
            for e in 0..self.core.elements[k].len() {
                let evr = self.core.elements[k][e];
                let core = &self.core;
                let value = match core.roles[k][e] {
                    Role::Derivative(j) => Some(core.d_der[j]),
                    Role::State(j) => Some(core.seed_x[j]),
                    Role::Block
                        if matches!(v.causality, Fmi3Causality::Output | Fmi3Causality::Local) =>
                    {
                        core.block
                            .output_directional(evr, &core.x, &core.seed_x, &core.seed_u)
                    }
                    _ => None,
                };
                match value {
                    Some(d) => out[i] = d,
                    None => {
                        return Err(self.fail(f, &format!("{} is not an unknown with a partial derivative here: unknowns are the state derivatives and outputs (2.2.11)", v.name)))
                    }
                }
                i += 1;
            }
        }
        Ok(())
    }

    fn prepared(&mut self, f: Func) -> Result<(), Status> {
        match self.core.block.prepare() {
            Ok(()) => Ok(()),
            Err(why) => Err(self.fail(f, &format!("the equations cannot be evaluated: {why}"))),
        }
    }

    fn check_lengths(
        &mut self,
        f: Func,
        unknowns: &[u32],
        knowns: &[u32],
        n_seed: usize,
        n_sensitivity: usize,
    ) -> Result<(), Status> {
        let (nu, nk) = (self.elements_of(f, unknowns)?, self.elements_of(f, knowns)?);
        let (seed_len, sens_len) = match f {
            Func::GetAdjointDerivative => (nu, nk),
            _ => (nk, nu),
        };
        if n_seed != seed_len || n_sensitivity != sens_len {
            return Err(self.fail(f, &format!("nSeed = {n_seed} and nSensitivity = {n_sensitivity}; the references hold {seed_len} and {sens_len} elements (2.2.11: arrays are serialized)")));
        }
        Ok(())
    }

    pub fn directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        sensitivity: &mut [f64],
    ) -> Status {
        let f = Func::GetDirectionalDerivative;
        let run = |s: &mut Self, sensitivity: &mut [f64]| -> Result<(), Status> {
            s.check_lengths(f, unknowns, knowns, seed.len(), sensitivity.len())?;
            s.prepared(f)?;
            s.jacobian_product(f, unknowns, knowns, seed, sensitivity)
        };
        match run(self, sensitivity) {
            Ok(()) => self.finite(f, sensitivity),
            Err(s) => s,
        }
    }

    /// sensitivity' = seed' J: entry k is seed . (J e_k), the k-th column from the same
    /// analytic product as the directional derivative.
    pub fn adjoint_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        sensitivity: &mut [f64],
    ) -> Status {
        let f = Func::GetAdjointDerivative;
        let run = |s: &mut Self, sensitivity: &mut [f64]| -> Result<(), Status> {
            s.check_lengths(f, unknowns, knowns, seed.len(), sensitivity.len())?;
            s.prepared(f)?;
            let mut unit = std::mem::take(&mut s.core.adjoint_unit);
            let mut column = std::mem::take(&mut s.core.adjoint_column);
            unit.clear();
            unit.resize(sensitivity.len(), 0.0);
            column.clear();
            column.resize(seed.len(), 0.0);
            let mut result = Ok(());
            for k in 0..sensitivity.len() {
                unit[k] = 1.0;
                result = s.jacobian_product(f, unknowns, knowns, &unit, &mut column);
                if result.is_err() {
                    break;
                }
                unit[k] = 0.0;
                sensitivity[k] = seed.iter().zip(&column).map(|(a, b)| a * b).sum();
            }
            s.core.adjoint_unit = unit;
            s.core.adjoint_column = column;
            result
        };
        match run(self, sensitivity) {
            Ok(()) => self.finite(f, sensitivity),
            Err(s) => s,
        }
    }

    fn finite(&self, f: Func, values: &[f64]) -> Status {
        match values.iter().position(|v| !v.is_finite()) {
            None => Status::Ok,
            Some(i) => {
                let t = self.clock.time;
                self.log(Status::Discard, &format!("{}: sensitivity {i} = {} at t = {t}: the state is outside the range the equations can be evaluated in", f.name(), values[i]));
                Status::Discard
            }
        }
    }

    /// The element-wise dependencies of a variable, from the N-mode variant's ModelStructure
    /// (the same sparsity the FMI 3.0 XML states per array). Before fmi3ExitInitializationMode
    /// they are the initial dependencies of an InitialUnknown on the knowns of Initialization
    /// Mode, `n_modes` among them; after it, those of an Output or a ContinuousStateDerivative
    /// (FMI 3.0 2.2.10).
    pub fn dependencies(&mut self, f: Func, dependent: u32) -> Result<Vec<Dependency>, Status> {
        let (k, v) = self.variable(f, dependent)?;
        let iface = self.iface;
        let initial = matches!(self.state, State::Instantiated | State::InitializationMode);
        if initial && !iface.initial_unknowns.contains(&dependent) {
            return Err(self.fail(f, &format!("{} is not an InitialUnknown of ModelStructure: before fmi3ExitInitializationMode the dependencies given are the initial ones (2.2.10)", v.name)));
        }
        let listed = iface.outputs.contains(&dependent)
            || iface.continuous_state_derivatives.contains(&dependent);
        if !initial && !listed {
            return Err(self.fail(f, &format!("{} is neither an Output nor a ContinuousStateDerivative of ModelStructure: it has no dependencies on knowns to give", v.name)));
        }
        let core = &self.core;
        let array = |k: usize| iface.variables[k].pattern.is_some();
        let on_n_modes = initial && iface.n_modes_dependents.contains(&dependent);
        let mut rows = Vec::new();
        for (e, &evr) in core.elements[k].iter().enumerate() {
            let element = if array(k) { e + 1 } else { 0 };
            let table = match initial {
                true => core.variant.initial_dependencies,
                false => core.variant.output_dependencies,
            };
            let deps = table
                .iter()
                .chain(if initial {
                    &[][..]
                } else {
                    core.variant.derivative_dependencies
                })
                .find(|(u, _)| *u == evr)
                .map(|(_, d)| *d)
                .unwrap_or(&[]);
            for dvr in deps {
                let (k2, e2) = core.owner[dvr];
                rows.push((
                    element,
                    iface.variables[k2].vr,
                    if array(k2) { e2 + 1 } else { 0 },
                    DEPENDENT,
                ));
            }
            if on_n_modes {
                rows.push((element, iface.n_modes_vr, 0, DEPENDENT));
            }
        }
        Ok(rows)
    }
}
