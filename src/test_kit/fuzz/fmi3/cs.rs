//! Co-Simulation: fmi3DoStep at the instance's time and off it, fmi3EnterStepMode and
//! fmi3GetOutputDerivatives (which these FMUs do not provide).

use super::*;

impl World {
    /// The instance's time: its independent variable where that can be read, else the last time
    /// the harness knows.
    fn current_time(&mut self, i: usize) -> f64 {
        let Some(slot) = self.slots[i].as_mut() else {
            return 0.0;
        };
        if let Some(vr) = Self::time_vr(slot.iface) {
            let mut t = f64::NAN;
            if x::fmi3GetFloat64(slot.c, &vr, 1, &mut t, 1) == OK && t.is_finite() {
                slot.time = t;
            }
        }
        slot.time
    }

    pub(super) fn do_step(&mut self, b: &mut Bytes, i: usize) {
        let time = self.current_time(i);
        let tc = match b.u8() % 16 {
            0..=11 => time,
            12 => time + time.abs().max(1.0) * 1e-10,
            13 => time + 1e-3,
            14 => time - 1.0,
            _ => b.real(time),
        };
        let mut h = match b.u8() % 16 {
            0..=9 => [1e-3, 1e-2, 5e-4, 0.1][b.below(4)],
            10 => 0.0,
            11 => -1e-3,
            12 => 2.0,
            _ => b.real(1e-3),
        };
        if h.is_nan() || h.abs() > 0.5 {
            if self.big_steps >= MAX_BIG_STEPS {
                h = 1e-3;
            } else {
                self.big_steps += 1;
            }
        }
        let no_prior = b.u8() % 2;
        let (mut event, mut terminate, mut early) = (7u8, 7u8, 7u8);
        let mut last = f64::NAN;
        let c = self.component(i);
        if self.trace {
            eprintln!("  fmi3DoStep({tc:e}, {h:e})");
        }
        let s = x::fmi3DoStep(
            c,
            tc,
            h,
            no_prior,
            &mut event,
            &mut terminate,
            &mut early,
            &mut last,
        );
        let s = self.check(i, "fmi3DoStep", s);
        if s == OK || s == DISCARD {
            for (what, flag) in [
                ("eventHandlingNeeded", event),
                ("terminateSimulation", terminate),
                ("earlyReturn", early),
            ] {
                assert_flag(&format!("fmi3DoStep {what}"), flag);
            }
            assert_eq!(
                early, 0,
                "FINDING: fmi3DoStep returned early, which it never may"
            );
        }
        if s == OK {
            assert!(
                last == tc + h,
                "FINDING: fmi3DoStep({tc:e}, {h:e}) OK with lastSuccessfulTime {last:e}"
            );
            assert_eq!(
                terminate, 0,
                "FINDING: fmi3DoStep OK with terminateSimulation"
            );
            if let Some(slot) = self.slots[i].as_mut() {
                slot.time = tc + h;
            }
        } else if s == DISCARD {
            self.discarded_step(i, (time, tc, h), terminate, last);
        }
    }

    /// fmi3DoStep's fmi3Discard (4.2.1): a step refused at a hard validity limit
    /// (terminateSimulation) leaves the FMU at the time it had (`time`, which the FMU found equal
    /// to tc within its tolerance); one the integrator could not finish stops inside the step.
    /// Either way lastSuccessfulTime is the FMU's time from then on.
    fn discarded_step(
        &mut self,
        i: usize,
        (time, tc, h): (f64, f64, f64),
        terminate: u8,
        last: f64,
    ) {
        if terminate == 1 {
            assert!(
                last == time,
                "FINDING: fmi3DoStep({tc:e}, {h:e}) refused with lastSuccessfulTime {last:e}, not the FMU's time {time:e}"
            );
        } else {
            assert!(
                last >= time.min(tc) && last <= tc + h,
                "FINDING: fmi3DoStep({tc:e}, {h:e}) discarded with lastSuccessfulTime {last:e}"
            );
        }
        if let Some(slot) = self.slots[i].as_mut() {
            slot.time = last;
        }
        let now = self.current_time(i);
        assert!(
            now == last,
            "FINDING: after a discarded fmi3DoStep the FMU is at {now:e}, lastSuccessfulTime {last:e}"
        );
    }

    pub(super) fn step_mode_and_output_derivatives(&mut self, b: &mut Bytes, i: usize) {
        if b.bool() {
            self.simple(i, "fmi3EnterStepMode", x::fmi3EnterStepMode);
            return;
        }
        let iface = self.iface_of(b, i);
        let (vrs, n) = self.vrs_and_count(b, i, iface);
        let orders: Vec<i32> = vrs.iter().map(|_| b.below(3) as i32).collect();
        let mut out = vec![f64::NAN; MAX_VECTOR];
        let s = x::fmi3GetOutputDerivatives(
            self.component(i),
            vrs.as_ptr(),
            vrs.len(),
            orders.as_ptr(),
            out.as_mut_ptr(),
            n,
        );
        if self.check(i, "fmi3GetOutputDerivatives", s) == OK {
            assert_finite("fmi3GetOutputDerivatives", &out[..n]);
        }
    }
}
