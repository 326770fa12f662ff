//! Model Exchange: fmi2SetTime, fmi2SetContinuousStates, the getters of the state vectors, the
//! event iteration, fmi2CompletedIntegratorStep and whole explicit Euler steps.

use super::*;

impl World {
    /// A vector length for an ME call: mostly the model's, sometimes another (fmi2Error).
    pub(super) fn length(&self, b: &mut Bytes, expected: usize) -> usize {
        match b.u8() % 16 {
            0..=11 => expected,
            12 => expected + 1,
            13 => expected.saturating_sub(1).max((expected == 0) as usize),
            14 => INTERFACES[b.below(2)].states.len(),
            _ => b.below(MAX_VECTOR + 1),
        }
    }

    /// The model's nx: the instance's, or either model's for a NULL component.
    pub(super) fn nx(&self, b: &mut Bytes, i: usize) -> usize {
        self.interface_of(b, i).states.len()
    }

    pub(super) fn set_time(&mut self, b: &mut Bytes, i: usize) {
        let time = self.slots[i].as_ref().map_or(0.0, |s| s.time);
        let t = match b.u8() % 16 {
            0..=7 => time + 1e-3,
            8 => time,
            9 => time + 0.1,
            10 => time - 1e-3,
            11 => [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][b.below(3)],
            12 => time + 1e300,
            _ => b.real(time),
        };
        if self.trace {
            eprintln!("  fmi2SetTime({t:e})");
        }
        let s = fmi2SetTime(self.component(i), t);
        self.check(i, "fmi2SetTime", s);
        if s == OK {
            assert!(t.is_finite(), "FINDING: fmi2SetTime({t}) returned fmi2OK");
            if let Some(slot) = self.slots[i].as_mut() {
                slot.time = t;
            }
        }
    }

    pub(super) fn set_continuous_states(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let expected = interface.states.len();
        let n = self.length(b, expected);
        let x: Vec<f64> = (0..n)
            .map(|k| {
                let v = b.real(interface.nominals.get(k).copied().unwrap_or(1.0));
                self.steer(v)
            })
            .collect();
        let pass_null = n > 0 && b.u8() % 32 == 0;
        let c = self.component(i);
        if self.trace {
            eprintln!("  fmi2SetContinuousStates({x:?}, nx = {n}, NULL {pass_null})");
        }
        let p = if pass_null { null() } else { x.as_ptr() };
        let s = fmi2SetContinuousStates(c, p, n);
        self.check(i, "fmi2SetContinuousStates", s);
        if n != expected || pass_null {
            assert_eq!(
                s, ERROR,
                "FINDING: fmi2SetContinuousStates with nx = {n} (the model has {expected}, NULL {pass_null}) returned {s}"
            );
        }
        if s == OK {
            assert!(
                x.iter().all(|v| v.is_finite()),
                "FINDING: fmi2SetContinuousStates({x:?}) returned fmi2OK"
            );
            // The states read back are the ones set.
            let mut back = vec![f64::NAN; n];
            let s2 = fmi2GetContinuousStates(c, back.as_mut_ptr(), n);
            self.check(i, "fmi2GetContinuousStates", s2);
            assert_eq!(
                s2, OK,
                "fmi2GetContinuousStates after fmi2SetContinuousStates"
            );
            assert!(
                back.iter().zip(&x).all(|(a, b)| a.to_bits() == b.to_bits()),
                "FINDING: fmi2GetContinuousStates gave {back:?} after fmi2SetContinuousStates({x:?})"
            );
        }
    }

    pub(super) fn get_vector(&mut self, b: &mut Bytes, i: usize, which: Vector) {
        let nx = self.nx(b, i);
        let expected = if which == Vector::EventIndicators {
            0
        } else {
            nx
        };
        let n = self.length(b, expected);
        let pass_null = n > 0 && b.u8() % 32 == 0;
        let mut v = vec![f64::NAN; n];
        let p = if pass_null {
            null_mut()
        } else {
            v.as_mut_ptr()
        };
        let c = self.component(i);
        let (what, s) = match which {
            Vector::States => ("fmi2GetContinuousStates", fmi2GetContinuousStates(c, p, n)),
            Vector::Nominals => (
                "fmi2GetNominalsOfContinuousStates",
                fmi2GetNominalsOfContinuousStates(c, p, n),
            ),
            Vector::Derivatives => ("fmi2GetDerivatives", fmi2GetDerivatives(c, p, n)),
            Vector::EventIndicators => ("fmi2GetEventIndicators", fmi2GetEventIndicators(c, p, n)),
        };
        self.check(i, what, s);
        if self.trace && s == OK {
            eprintln!("  {what} = {v:?}");
        }
        if n != expected || pass_null {
            assert_eq!(
                s, ERROR,
                "FINDING: {what} with length {n} (the model has {expected}, NULL {pass_null}) returned {s}"
            );
        }
        if s == OK {
            let vrs: &[u32] = match which {
                Vector::Derivatives => self.slots[i]
                    .as_ref()
                    .map_or(&[], |s| s.interface.derivatives),
                _ => self.slots[i].as_ref().map_or(&[], |s| s.interface.states),
            };
            assert_finite(what, vrs, &v);
            if which == Vector::Nominals {
                assert!(
                    v.iter().all(|x| *x > 0.0),
                    "FINDING: {what} = {v:?}, a nominal <= 0"
                );
            }
        }
    }

    pub(super) fn new_discrete_states(&mut self, b: &mut Bytes, i: usize) -> Option<Fmi2EventInfo> {
        let mut info = Fmi2EventInfo {
            new_discrete_states_needed: 7,
            terminate_simulation: 7,
            nominals_of_continuous_states_changed: 7,
            values_of_continuous_states_changed: 7,
            next_event_time_defined: 7,
            next_event_time: f64::NAN,
        };
        let pass_null = b.u8() % 32 == 0;
        let p = if pass_null { null_mut() } else { &mut info };
        let s = fmi2NewDiscreteStates(self.component(i), p);
        self.check(i, "fmi2NewDiscreteStates", s);
        if pass_null {
            assert_eq!(
                s, ERROR,
                "FINDING: fmi2NewDiscreteStates(NULL) returned {s}"
            );
        }
        if s != OK {
            return None;
        }
        for v in [
            info.new_discrete_states_needed,
            info.terminate_simulation,
            info.nominals_of_continuous_states_changed,
            info.values_of_continuous_states_changed,
            info.next_event_time_defined,
        ] {
            assert!(
                v == 0 || v == 1,
                "FINDING: fmi2NewDiscreteStates returned fmi2OK and the fmi2Boolean {v}: {info:?}"
            );
        }
        if info.next_event_time_defined == 1 {
            assert!(
                info.next_event_time.is_finite(),
                "FINDING: fmi2NewDiscreteStates: nextEventTime = {}",
                info.next_event_time
            );
        }
        Some(info)
    }

    /// Returns enterEventMode after fmi2OK.
    pub(super) fn completed_integrator_step(&mut self, b: &mut Bytes, i: usize) -> Option<bool> {
        let no_prior = b.u8() as c_int % 3;
        let (mut enter, mut terminate) = (7 as c_int, 7 as c_int);
        let null_kind = if b.u8() % 32 == 0 { 1 + b.below(2) } else { 0 };
        let pe = if null_kind == 1 {
            null_mut()
        } else {
            &mut enter
        };
        let pt = if null_kind == 2 {
            null_mut()
        } else {
            &mut terminate
        };
        let s = fmi2CompletedIntegratorStep(self.component(i), no_prior, pe, pt);
        self.check(i, "fmi2CompletedIntegratorStep", s);
        if null_kind != 0 {
            assert_eq!(
                s, ERROR,
                "FINDING: fmi2CompletedIntegratorStep with a NULL output returned {s}"
            );
        }
        if s != OK {
            return None;
        }
        assert!(
            (enter == 0 || enter == 1) && (terminate == 0 || terminate == 1),
            "FINDING: fmi2CompletedIntegratorStep returned fmi2OK and enterEventMode = {enter}, terminateSimulation = {terminate}"
        );
        Some(enter == 1)
    }

    /// The event iteration of an ME master: fmi2EnterEventMode, fmi2NewDiscreteStates until no
    /// new discrete states are needed (at most 4 times), fmi2EnterContinuousTimeMode.
    pub(super) fn event_iteration(&mut self, b: &mut Bytes, i: usize) {
        if b.u8() % 4 != 0 {
            self.simple(i, "fmi2EnterEventMode", fmi2EnterEventMode);
        }
        for _ in 0..4 {
            match self.new_discrete_states(b, i) {
                Some(info) if info.new_discrete_states_needed == 1 => continue,
                _ => break,
            }
        }
        self.simple(
            i,
            "fmi2EnterContinuousTimeMode",
            fmi2EnterContinuousTimeMode,
        );
    }

    /// A typical ME master step (explicit Euler): x and dx at t, fmi2SetTime(t + h),
    /// fmi2SetContinuousStates(x + h dx), fmi2CompletedIntegratorStep, an event iteration if
    /// asked for, then fmi2GetReal of some variables.
    pub(super) fn me_step(&mut self, b: &mut Bytes, i: usize) {
        let nx = self.nx(b, i);
        let time = self.slots[i].as_ref().map_or(0.0, |s| s.time);
        let h = match b.u8() % 16 {
            0..=9 => 1e-3,
            10 | 11 => 1e-2,
            12 => 0.1,
            13 => 1e-6,
            _ => b.real(1e-3),
        };
        let c = self.component(i);
        let mut dx = vec![f64::NAN; nx];
        let s = fmi2GetDerivatives(c, dx.as_mut_ptr(), nx);
        self.check(i, "fmi2GetDerivatives", s);
        let dx_ok = s == OK;
        if dx_ok {
            let vrs = self.slots[i]
                .as_ref()
                .map_or(&[][..], |s| s.interface.derivatives);
            assert_finite("fmi2GetDerivatives", vrs, &dx);
        }
        let mut x = vec![f64::NAN; nx];
        let s = fmi2GetContinuousStates(c, x.as_mut_ptr(), nx);
        self.check(i, "fmi2GetContinuousStates", s);
        let x_ok = s == OK;
        if x_ok {
            let vrs = self.slots[i]
                .as_ref()
                .map_or(&[][..], |s| s.interface.states);
            assert_finite("fmi2GetContinuousStates", vrs, &x);
        }
        let t = time + h;
        if self.trace {
            eprintln!("  ME step t = {time:e} + h = {h:e}, x = {x:?}, dx = {dx:?}");
        }
        let s = fmi2SetTime(c, t);
        self.check(i, "fmi2SetTime", s);
        if s == OK {
            assert!(t.is_finite(), "FINDING: fmi2SetTime({t}) returned fmi2OK");
            if let Some(slot) = self.slots[i].as_mut() {
                slot.time = t;
            }
        }
        if x_ok {
            let next: Vec<f64> = if dx_ok {
                x.iter()
                    .zip(&dx)
                    .map(|(x, d)| self.steer(x + h * d))
                    .collect()
            } else {
                x
            };
            let s = fmi2SetContinuousStates(c, next.as_ptr(), nx);
            self.check(i, "fmi2SetContinuousStates", s);
            if s == OK {
                assert!(
                    next.iter().all(|v| v.is_finite()),
                    "FINDING: fmi2SetContinuousStates({next:?}) returned fmi2OK"
                );
            }
        }
        if self.completed_integrator_step(b, i) == Some(true) {
            self.event_iteration(b, i);
        }
        self.get_real(b, i);
    }
}
