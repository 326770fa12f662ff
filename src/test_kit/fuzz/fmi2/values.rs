//! fmi2Get/Set Real, Integer, Boolean and String: the value references the fuzzer picks (mostly the
//! model's, some of the other model's, some random) and the values it sets.

use super::*;

impl World {
    /// Value references: mostly ones the model declares, some of the other model, some random.
    pub(super) fn vr(&self, b: &mut Bytes, interface: &Interface) -> u32 {
        match b.u8() % 16 {
            0..=11 => interface.variables[b.below(interface.variables.len())].vr,
            12 | 13 => {
                let other = INTERFACES[b.below(2)];
                other.variables[b.below(other.variables.len())].vr
            }
            14 => [u32::MAX, 9999, 1 << 31, 5][b.below(4)],
            _ => b.u32(),
        }
    }

    pub(super) fn vrs(&self, b: &mut Bytes, interface: &Interface) -> Vec<u32> {
        let n = match b.u8() % 8 {
            0 => 0,
            1..=4 => 1,
            5 | 6 => 2 + b.below(4),
            _ => interface.variables.len(),
        };
        if n == interface.variables.len() && b.bool() {
            return interface.variables.iter().map(|v| v.vr).collect();
        }
        (0..n).map(|_| self.vr(b, interface)).collect()
    }

    pub(super) fn typical(interface: &Interface, vr: u32) -> f64 {
        interface
            .find(BaseType::Real, vr)
            .and_then(|v| match v.start {
                Some(crate::interface::Start::Number(x)) => Some(x),
                _ => None,
            })
            .filter(|x| *x != 0.0)
            .unwrap_or(1.0)
    }

    pub(super) fn time_vr(interface: &Interface) -> Option<u32> {
        interface
            .variables
            .iter()
            .find(|v| v.causality == Causality::Independent)
            .map(|v| v.vr)
    }

    /// The instance's interface, or for a NULL component either (taking one byte).
    pub(super) fn interface_of(&self, b: &mut Bytes, i: usize) -> &'static Interface {
        match &self.slots[i] {
            Some(slot) => slot.interface,
            None => INTERFACES[b.below(2)],
        }
    }

    pub(super) fn get_real(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let vrs = self.vrs(b, interface);
        let mut values = vec![f64::NAN; vrs.len()];
        let c = self.component(i);
        let s = if vrs.is_empty() && b.bool() {
            fmi2GetReal(c, null(), 0, null_mut())
        } else {
            fmi2GetReal(c, vrs.as_ptr(), vrs.len(), values.as_mut_ptr())
        };
        self.check(i, "fmi2GetReal", s);
        if s == OK {
            for (vr, v) in vrs.iter().zip(&values) {
                assert!(
                    v.is_finite(),
                    "FINDING: fmi2GetReal returned fmi2OK with vr {vr} = {v} (last log {:?})",
                    self.last_message(i)
                );
            }
        }
    }

    pub(super) fn set_real(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let vrs = self.vrs(b, interface);
        let values: Vec<f64> = vrs
            .iter()
            .map(|&vr| b.real(Self::typical(interface, vr)))
            .collect();
        let c = self.component(i);
        if self.trace {
            eprintln!("  fmi2SetReal({vrs:?}, {values:?})");
        }
        let s = if vrs.is_empty() && b.bool() {
            fmi2SetReal(c, null(), 0, null())
        } else {
            fmi2SetReal(c, vrs.as_ptr(), vrs.len(), values.as_ptr())
        };
        self.check(i, "fmi2SetReal", s);
    }

    pub(super) fn integers(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let vrs = self.vrs(b, interface);
        let c = self.component(i);
        if b.bool() {
            let mut values = vec![-7; vrs.len()];
            let s = fmi2GetInteger(c, vrs.as_ptr(), vrs.len(), values.as_mut_ptr());
            self.check(i, "fmi2GetInteger", s);
        } else {
            let values: Vec<c_int> = vrs.iter().map(|_| b.integer()).collect();
            let s = if vrs.is_empty() && b.bool() {
                fmi2SetInteger(c, null(), 0, null())
            } else {
                fmi2SetInteger(c, vrs.as_ptr(), vrs.len(), values.as_ptr())
            };
            self.check(i, "fmi2SetInteger", s);
        }
    }

    pub(super) fn booleans_strings(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let vrs = self.vrs(b, interface);
        let n = vrs.len();
        let c = self.component(i);
        let null_arrays = n == 0 && b.bool();
        let vp = if null_arrays { null() } else { vrs.as_ptr() };
        let strings: Vec<CString> = (0..n)
            .map(|k| CString::new(format!("s{k} %s")).unwrap())
            .collect();
        let string_ptrs: Vec<*const c_char> = strings.iter().map(|s| s.as_ptr()).collect();
        let (what, s) = match b.u8() % 4 {
            0 => {
                let mut v = vec![0 as c_int; n];
                let p = if null_arrays {
                    null_mut()
                } else {
                    v.as_mut_ptr()
                };
                ("fmi2GetBoolean", fmi2GetBoolean(c, vp, n, p))
            }
            1 => {
                let v: Vec<c_int> = (0..n).map(|_| b.integer()).collect();
                let p = if null_arrays { null() } else { v.as_ptr() };
                ("fmi2SetBoolean", fmi2SetBoolean(c, vp, n, p))
            }
            2 => {
                let mut v = vec![null::<c_char>(); n];
                let p = if null_arrays {
                    null_mut()
                } else {
                    v.as_mut_ptr()
                };
                let s = fmi2GetString(c, vp, n, p);
                if s == OK {
                    for q in v {
                        assert!(!q.is_null(), "fmi2GetString returned OK and a NULL string");
                    }
                }
                ("fmi2GetString", s)
            }
            _ => {
                let p = if null_arrays {
                    null()
                } else {
                    string_ptrs.as_ptr()
                };
                ("fmi2SetString", fmi2SetString(c, vp, n, p))
            }
        };
        self.check(i, what, s);
    }
}
