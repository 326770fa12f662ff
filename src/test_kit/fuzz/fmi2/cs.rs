//! Co-Simulation: fmi2DoStep at the instance's time and off it, the status queries, and the
//! functions these FMUs do not provide (input derivatives, output derivatives, fmi2CancelStep).

use super::*;

impl World {
    pub(super) fn current_time(&mut self, i: usize) -> f64 {
        let Some(slot) = self.slots[i].as_mut() else {
            return 0.0;
        };
        if let Some(vr) = Self::time_vr(slot.interface) {
            let mut t = f64::NAN;
            if fmi2GetReal(slot.c, &vr, 1, &mut t) == OK && t.is_finite() {
                slot.time = t;
            }
        }
        slot.time
    }

    pub(super) fn do_step(&mut self, b: &mut Bytes, i: usize) {
        let time = self.current_time(i);
        let tc = match b.u8() % 16 {
            0..=11 => time,
            12 => time + time.abs().max(1.0) * 1e-10, // within the documented tolerance
            13 => time + 1e-3,
            14 => time - 1.0,
            _ => b.real(time),
        };
        let mut h = match b.u8() % 16 {
            0..=5 => 1e-3,
            6 | 7 => 1e-2,
            8 => 0.1,
            9 => 0.0,
            10 => -1e-3,
            11 => [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][b.below(3)],
            12 => 1e-300,
            13 => [1.0, 10.0, 1e3, 1e300][b.below(4)],
            _ => b.real(1e-3),
        };
        let big = h.is_finite() && h > 0.5;
        if big {
            if self.big_steps >= MAX_BIG_STEPS {
                h = 1e-3;
            } else {
                self.big_steps += 1;
            }
        }
        let no_prior = b.u8() as c_int % 3;
        let c = self.component(i);
        if self.trace {
            eprintln!("  fmi2DoStep(tc = {tc:e}, h = {h:e}, noSetFMUStatePriorToCurrentPoint = {no_prior})");
        }
        let s = fmi2DoStep(c, tc, h, no_prior);
        self.check(i, "fmi2DoStep", s);
        if let Some(slot) = self.slots[i].as_mut() {
            if s == OK {
                slot.time = tc + h;
            } else if s == 2 {
                let mut t = f64::NAN;
                let rs = fmi2GetRealStatus(c, 2, &mut t);
                assert!((0..=4).contains(&rs) && rs != FATAL);
                if rs == OK {
                    assert!(t.is_finite(), "FINDING: fmi2LastSuccessfulTime = {t}");
                    slot.time = t;
                }
            }
        }
    }

    /// The Co-Simulation functions these FMUs do not support (canInterpolateInputs,
    /// maxOutputDerivativeOrder = 0, synchronous fmi2DoStep).
    pub(super) fn unsupported(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let vrs = self.vrs(b, interface);
        let n = vrs.len();
        let orders = vec![1 as c_int; n];
        let values = vec![0.5f64; n];
        let mut out = vec![f64::NAN; n];
        let c = self.component(i);
        let (what, s) = match b.u8() % 3 {
            0 => (
                "fmi2SetRealInputDerivatives",
                fmi2SetRealInputDerivatives(c, vrs.as_ptr(), n, orders.as_ptr(), values.as_ptr()),
            ),
            1 => {
                let s = fmi2GetRealOutputDerivatives(
                    c,
                    vrs.as_ptr(),
                    n,
                    orders.as_ptr(),
                    out.as_mut_ptr(),
                );
                if s == OK {
                    assert_finite("fmi2GetRealOutputDerivatives", &vrs, &out);
                }
                ("fmi2GetRealOutputDerivatives", s)
            }
            _ => ("fmi2CancelStep", fmi2CancelStep(c)),
        };
        self.check(i, what, s);
    }

    pub(super) fn status(&mut self, b: &mut Bytes, i: usize) {
        let c = self.component(i);
        let kind = match b.u8() % 4 {
            0 => b.u32() as c_int,
            k => k as c_int - 1,
        };
        let null_out = b.u8() % 8 == 0;
        let (what, s) = match b.u8() % 5 {
            0 => {
                let mut v = 0;
                (
                    "fmi2GetStatus",
                    fmi2GetStatus(c, kind, if null_out { null_mut() } else { &mut v }),
                )
            }
            1 => {
                let mut v = f64::NAN;
                let s = fmi2GetRealStatus(c, kind, if null_out { null_mut() } else { &mut v });
                if s == OK {
                    assert!(
                        v.is_finite(),
                        "FINDING: fmi2GetRealStatus({kind}) = {v} with fmi2OK"
                    );
                }
                ("fmi2GetRealStatus", s)
            }
            2 => {
                let mut v = 0;
                (
                    "fmi2GetIntegerStatus",
                    fmi2GetIntegerStatus(c, kind, if null_out { null_mut() } else { &mut v }),
                )
            }
            3 => {
                let mut v = 0;
                (
                    "fmi2GetBooleanStatus",
                    fmi2GetBooleanStatus(c, kind, if null_out { null_mut() } else { &mut v }),
                )
            }
            _ => {
                let mut v = null();
                (
                    "fmi2GetStringStatus",
                    fmi2GetStringStatus(c, kind, if null_out { null_mut() } else { &mut v }),
                )
            }
        };
        self.check(i, what, s);
    }
}
