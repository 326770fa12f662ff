//! Model Exchange (and the event iteration both interfaces share): fmi3SetTime,
//! fmi3SetContinuousStates, the getters of the state vectors, fmi3UpdateDiscreteStates,
//! fmi3CompletedIntegratorStep, the counts, and whole explicit Euler steps.

use super::*;

impl World {
    pub(super) fn set_time(&mut self, b: &mut Bytes, i: usize) {
        let time = self.slots[i].as_ref().map_or(0.0, |s| s.time);
        let t = match b.u8() % 8 {
            0..=4 => time + [1e-3, 0.0, 1e-6][b.below(3)],
            5 => time - 1.0,
            _ => b.real(time),
        };
        let s = x::fmi3SetTime(self.component(i), t);
        if self.check(i, "fmi3SetTime", s) == OK {
            assert!(t.is_finite(), "FINDING: fmi3SetTime({t}) returned fmi3OK");
            if let Some(slot) = self.slots[i].as_mut() {
                slot.time = t;
            }
        }
    }

    pub(super) fn set_continuous_states(&mut self, b: &mut Bytes, i: usize) {
        let nx = self.nx(i);
        let n = self.length(b, nx);
        let values = padded((0..n).map(|_| b.real(0.1)).collect(), 0.1);
        let c = self.component(i);
        let s = x::fmi3SetContinuousStates(c, values.as_ptr(), n);
        if self.check(i, "fmi3SetContinuousStates", s) == OK {
            assert!(
                values[..n].iter().all(|v| v.is_finite()),
                "FINDING: fmi3SetContinuousStates accepted {:?}",
                &values[..n]
            );
            let mut back = vec![f64::NAN; n];
            let s = x::fmi3GetContinuousStates(c, back.as_mut_ptr(), n);
            self.check(i, "fmi3GetContinuousStates", s);
            if s == OK {
                assert_eq!(
                    back,
                    values[..n],
                    "FINDING: fmi3GetContinuousStates gave back other states"
                );
            }
        }
    }

    pub(super) fn get_vector(&mut self, b: &mut Bytes, i: usize) {
        let which = b.u8() % 4;
        let expected = if which == 3 { 0 } else { self.nx(i) };
        let n = self.length(b, expected);
        let mut out = vec![f64::NAN; MAX_VECTOR];
        let c = self.component(i);
        let p = if b.u8() % 16 == 0 {
            null_mut()
        } else {
            out.as_mut_ptr()
        };
        let (what, s) = match which {
            0 => (
                "fmi3GetContinuousStates",
                x::fmi3GetContinuousStates(c, p, n),
            ),
            1 => (
                "fmi3GetNominalsOfContinuousStates",
                x::fmi3GetNominalsOfContinuousStates(c, p, n),
            ),
            2 => (
                "fmi3GetContinuousStateDerivatives",
                x::fmi3GetContinuousStateDerivatives(c, p, n),
            ),
            _ => ("fmi3GetEventIndicators", x::fmi3GetEventIndicators(c, p, n)),
        };
        if self.check(i, what, s) == OK && !p.is_null() {
            assert_finite(what, &out[..n]);
            if which == 1 {
                assert!(
                    out[..n].iter().all(|v| *v > 0.0),
                    "FINDING: {what}: {:?}",
                    &out[..n]
                );
            }
        }
    }

    pub(super) fn update_discrete_states(&mut self, _b: &mut Bytes, i: usize) {
        let mut flags = [7u8; 5];
        let mut next = f64::NAN;
        let [a, b, c, d, e] = &mut flags;
        let s = x::fmi3UpdateDiscreteStates(self.component(i), a, b, c, d, e, &mut next);
        if self.check(i, "fmi3UpdateDiscreteStates", s) == OK {
            for f in flags {
                assert_flag("fmi3UpdateDiscreteStates", f);
            }
        }
    }

    pub(super) fn completed_integrator_step(&mut self, b: &mut Bytes, i: usize) {
        let (mut event, mut terminate) = (7u8, 7u8);
        let s = x::fmi3CompletedIntegratorStep(
            self.component(i),
            b.u8() % 2,
            &mut event,
            &mut terminate,
        );
        if self.check(i, "fmi3CompletedIntegratorStep", s) == OK {
            assert_flag("fmi3CompletedIntegratorStep enterEventMode", event);
            assert_flag("fmi3CompletedIntegratorStep terminateSimulation", terminate);
        }
    }

    /// fmi3GetNumberOfContinuousStates and EventIndicators follow n_modes.
    pub(super) fn counts(&mut self, i: usize) {
        let c = self.component(i);
        let mut n = usize::MAX;
        let s = x::fmi3GetNumberOfContinuousStates(c, &mut n);
        if self.check(i, "fmi3GetNumberOfContinuousStates", s) == OK {
            if let Some(modes) = self.n_modes(i) {
                let plant = self.slots[i].as_ref().is_some_and(|s| s.plant());
                let expected = if plant { 2 + 2 * modes } else { 0 };
                assert_eq!(
                    n, expected,
                    "FINDING: {n} continuous states at n_modes = {modes}"
                );
            }
        }
        let mut n = usize::MAX;
        let s = x::fmi3GetNumberOfEventIndicators(c, &mut n);
        if self.check(i, "fmi3GetNumberOfEventIndicators", s) == OK {
            assert_eq!(n, 0, "FINDING: {n} event indicators");
        }
    }

    /// One explicit Euler step the way an ME importer makes it: time, inputs, derivatives,
    /// states, fmi3CompletedIntegratorStep.
    pub(super) fn me_step(&mut self, b: &mut Bytes, i: usize) {
        let nx = self.nx(i);
        let h = [1e-3, 1e-4, 1e-2][b.below(3)];
        let t = self.slots[i].as_ref().map_or(0.0, |s| s.time) + h;
        let c = self.component(i);
        if self.check(i, "fmi3SetTime", x::fmi3SetTime(c, t)) == OK {
            if let Some(slot) = self.slots[i].as_mut() {
                slot.time = t;
            }
        }
        if b.u8() % 2 == 0 {
            self.set_float64(b, i);
        }
        let (mut xs, mut dx) = (vec![0.0; nx], vec![0.0; nx]);
        let s1 = x::fmi3GetContinuousStates(c, xs.as_mut_ptr(), nx);
        let s2 = x::fmi3GetContinuousStateDerivatives(c, dx.as_mut_ptr(), nx);
        self.check(i, "fmi3GetContinuousStates", s1);
        self.check(i, "fmi3GetContinuousStateDerivatives", s2);
        if s1 == OK && s2 == OK {
            assert_finite("fmi3GetContinuousStateDerivatives", &dx);
            for k in 0..nx {
                xs[k] += h * dx[k];
            }
            let s = x::fmi3SetContinuousStates(c, xs.as_ptr(), nx);
            self.check(i, "fmi3SetContinuousStates", s);
        }
        self.completed_integrator_step(b, i);
    }
}
