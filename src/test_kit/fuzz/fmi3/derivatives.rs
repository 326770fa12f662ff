//! fmi3GetDirectionalDerivative and fmi3GetAdjointDerivative (unknowns and knowns the model
//! declares or not, seeds finite, huge or not finite, lengths right or wrong), and the variable
//! dependencies.

use super::*;
use crate::fmi3::interface::Fmi3Causality;

impl World {
    /// A reference for a derivative: mostly an output, state, derivative or input of the model,
    /// sometimes any (see `vr`).
    fn dd_vr(&self, b: &mut Bytes, iface: &Fmi3Interface) -> u32 {
        let of = |c: Fmi3Causality| -> Vec<u32> {
            iface
                .variables
                .iter()
                .filter(|v| v.causality == c)
                .map(|v| v.vr)
                .collect()
        };
        let list: Vec<u32> = match b.u8() % 8 {
            0 | 1 => iface.outputs.to_vec(),
            2 | 3 => iface.continuous_state_derivatives.to_vec(),
            4 | 5 => of(Fmi3Causality::Input),
            6 => of(Fmi3Causality::Local),
            _ => Vec::new(),
        };
        if list.is_empty() {
            self.vr(b, iface)
        } else {
            list[b.below(list.len())]
        }
    }

    /// The number of values of these references at the instance's n_modes.
    fn values_of(&self, i: usize, iface: &Fmi3Interface, vrs: &[u32]) -> usize {
        let n_modes = self.n_modes(i).unwrap_or(iface.n_modes_start);
        vrs.iter()
            .map(|&vr| match iface.find(vr) {
                Some((_, v)) if v.pattern.is_some() => n_modes,
                _ => 1,
            })
            .sum()
    }

    pub(super) fn derivative(&mut self, b: &mut Bytes, i: usize) {
        let iface = self.iface_of(b, i);
        let unknowns: Vec<u32> = (0..1 + b.below(3)).map(|_| self.dd_vr(b, iface)).collect();
        let knowns: Vec<u32> = (0..1 + b.below(3)).map(|_| self.dd_vr(b, iface)).collect();
        let adjoint = b.bool();
        let (n_seed, n_out) = {
            let (u, k) = (
                self.values_of(i, iface, &unknowns),
                self.values_of(i, iface, &knowns),
            );
            if adjoint {
                (u, k)
            } else {
                (k, u)
            }
        };
        let (ns, nsens) = (self.length(b, n_seed), self.length(b, n_out));
        let seed = padded(
            (0..ns)
                .map(|_| match b.u8() % 8 {
                    0 => b.real(1.0),
                    _ => 1.0,
                })
                .collect(),
            1.0,
        );
        let mut out = vec![f64::NAN; MAX_VECTOR];
        let c = self.component(i);
        let f = if adjoint {
            x::fmi3GetAdjointDerivative
        } else {
            x::fmi3GetDirectionalDerivative
        };
        let what = if adjoint {
            "fmi3GetAdjointDerivative"
        } else {
            "fmi3GetDirectionalDerivative"
        };
        let s = f(
            c,
            unknowns.as_ptr(),
            unknowns.len(),
            knowns.as_ptr(),
            knowns.len(),
            seed.as_ptr(),
            ns,
            out.as_mut_ptr(),
            nsens,
        );
        if self.check(i, what, s) == OK && seed[..ns].iter().all(|v| v.abs() <= 1e6) {
            assert_finite(&format!("{what}({unknowns:?}, {knowns:?})"), &out[..nsens]);
        }
    }

    pub(super) fn dependencies(&mut self, b: &mut Bytes, i: usize) {
        let iface = self.iface_of(b, i);
        let dependent = self.dd_vr(b, iface);
        let c = self.component(i);
        let mut count = usize::MAX;
        let s = x::fmi3GetNumberOfVariableDependencies(c, dependent, &mut count);
        if self.check(i, "fmi3GetNumberOfVariableDependencies", s) != OK {
            return;
        }
        assert!(
            count < 10_000,
            "FINDING: {count} dependencies of {dependent}"
        );
        let n = self.length(b, count);
        let (mut de, mut ind, mut ie, mut kinds) = (
            vec![0usize; n],
            vec![0u32; n],
            vec![0usize; n],
            vec![-1i32; n],
        );
        let s = x::fmi3GetVariableDependencies(
            c,
            dependent,
            de.as_mut_ptr(),
            ind.as_mut_ptr(),
            ie.as_mut_ptr(),
            kinds.as_mut_ptr(),
            n,
        );
        if self.check(i, "fmi3GetVariableDependencies", s) == OK {
            assert_eq!(
                n, count,
                "FINDING: fmi3GetVariableDependencies OK for {n} of {count}"
            );
            for k in 0..n {
                assert!(
                    iface.find(ind[k]).is_some(),
                    "FINDING: {dependent} depends on the unknown reference {}",
                    ind[k]
                );
                assert!(
                    (0..=5).contains(&kinds[k]),
                    "FINDING: dependency kind {}",
                    kinds[k]
                );
            }
        }
    }
}
