//! fmi2GetDirectionalDerivative: unknowns and knowns the model declares or not, finite and
//! overflowing seeds.

use super::*;

impl World {
    /// The last message the logger got for slot i, this operation's included.
    pub(super) fn last_message(&self, i: usize) -> String {
        self.slots[i].as_ref().map_or_else(String::new, |s| {
            s.log
                .entries()
                .last()
                .map_or_else(|| s.last.clone(), |e| e.message.clone())
        })
    }

    /// A value reference for fmi2GetDirectionalDerivative: mostly a state, derivative, input or
    /// output of the model, sometimes any (see `vr`).
    pub(super) fn dd_vr(&self, b: &mut Bytes, interface: &Interface) -> u32 {
        let outputs: Vec<u32> = interface
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .map(|v| v.vr)
            .collect();
        let list: &[u32] = match b.u8() % 8 {
            0 | 1 => interface.states,
            2 | 3 => interface.derivatives,
            4 | 5 => interface.inputs,
            6 => &outputs,
            _ => &[],
        };
        if list.is_empty() {
            self.vr(b, interface)
        } else {
            list[b.below(list.len())]
        }
    }

    /// fmi2GetDirectionalDerivative: unknowns mostly derivatives and outputs, knowns mostly
    /// states and inputs (the allowed ones for ME; CS allows only inputs as knowns).
    pub(super) fn directional_derivative(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let outputs: Vec<u32> = interface
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Output && v.ty.base() == BaseType::Real)
            .map(|v| v.vr)
            .collect();
        let unknowns: Vec<u32> = match b.u8() % 8 {
            0 => Vec::new(),
            1..=4 => vec![self.dd_vr(b, interface)],
            5 => (0..2 + b.below(4))
                .map(|_| self.dd_vr(b, interface))
                .collect(),
            6 => interface.derivatives.to_vec(),
            _ => [interface.derivatives, &outputs].concat(),
        };
        let knowns: Vec<u32> = match b.u8() % 8 {
            0 => Vec::new(),
            1..=4 => vec![self.dd_vr(b, interface)],
            5 => (0..2 + b.below(4))
                .map(|_| self.dd_vr(b, interface))
                .collect(),
            6 => interface.inputs.to_vec(),
            _ => [interface.states, interface.inputs].concat(),
        };
        let seeds: Vec<f64> = knowns
            .iter()
            .map(|_| match b.u8() % 8 {
                0..=5 => [1.0, -1.0, 0.5, 0.0, 2.0, 1e-3][b.below(6)],
                _ => {
                    let v = b.real(1.0);
                    self.steer(v)
                }
            })
            .collect();
        let mut out = vec![f64::NAN; unknowns.len()];
        // Rarely a NULL array of length > 0 (refused with fmi2Error).
        let null_kind = if b.u8() % 32 == 0 { 1 + b.below(4) } else { 0 };
        let pu = if null_kind == 1 {
            null()
        } else {
            unknowns.as_ptr()
        };
        let pk = if null_kind == 2 {
            null()
        } else {
            knowns.as_ptr()
        };
        let ps = if null_kind == 3 {
            null()
        } else {
            seeds.as_ptr()
        };
        let po = if null_kind == 4 {
            null_mut()
        } else {
            out.as_mut_ptr()
        };
        let c = self.component(i);
        if self.trace {
            eprintln!(
                "  fmi2GetDirectionalDerivative(unknowns {unknowns:?}, knowns {knowns:?}, seeds {seeds:?})"
            );
        }
        let s = fmi2GetDirectionalDerivative(c, pu, unknowns.len(), pk, knowns.len(), ps, po);
        self.check(i, "fmi2GetDirectionalDerivative", s);
        let broken = match null_kind {
            1 | 4 => !unknowns.is_empty(),
            2 | 3 => !knowns.is_empty(),
            _ => false,
        };
        if broken {
            assert_eq!(
                s, ERROR,
                "FINDING: fmi2GetDirectionalDerivative with a NULL array returned {s}"
            );
        }
        if s == OK {
            if self.trace {
                eprintln!("  = {out:?}");
            }
            if seeds.iter().all(|v| v.is_finite()) {
                for (vr, v) in unknowns.iter().zip(&out) {
                    assert!(
                        v.is_finite(),
                        "FINDING: fmi2GetDirectionalDerivative returned fmi2OK with d{vr} = {v} for the finite seeds {seeds:?} of {knowns:?}"
                    );
                }
            }
        }
    }
}
