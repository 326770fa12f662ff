//! fmi3Get/Set of every type: the value references the fuzzer picks (mostly the model's, some of
//! the other model's, some random), value counts (an array has n_modes values) and values.

use super::*;
use crate::fmi3::interface::{Fmi3Causality, Fmi3Type};

impl World {
    /// A value reference: mostly one the model declares, some of the other model, some random.
    pub(super) fn vr(&self, b: &mut Bytes, iface: &Fmi3Interface) -> u32 {
        match b.u8() % 16 {
            0..=11 => iface.variables[b.below(iface.variables.len())].vr,
            12 | 13 => {
                let other = ALL[b.below(2)];
                other.variables[b.below(other.variables.len())].vr
            }
            14 => [u32::MAX, 9999, 1 << 31, 5][b.below(4)],
            _ => b.u32(),
        }
    }

    /// Up to four references, and the number of values they hold at this n_modes (an array is
    /// n_modes values, an unknown reference counts one), then that count perturbed.
    pub(super) fn vrs_and_count(
        &self,
        b: &mut Bytes,
        i: usize,
        iface: &Fmi3Interface,
    ) -> (Vec<u32>, usize) {
        let n = match b.u8() % 8 {
            0 => 0,
            1..=5 => 1,
            _ => 2 + b.below(3),
        };
        let vrs: Vec<u32> = (0..n).map(|_| self.vr(b, iface)).collect();
        let n_modes = self.n_modes(i).unwrap_or(iface.n_modes_start);
        let values: usize = vrs
            .iter()
            .map(|&vr| match iface.find(vr) {
                Some((_, v)) if v.pattern.is_some() => n_modes,
                _ => 1,
            })
            .sum();
        (vrs, self.length(b, values))
    }

    pub(super) fn get_float64(&mut self, b: &mut Bytes, i: usize) {
        let iface = self.iface_of(b, i);
        let (vrs, n) = self.vrs_and_count(b, i, iface);
        let mut out = vec![f64::NAN; MAX_VECTOR];
        let s = x::fmi3GetFloat64(
            self.component(i),
            vrs.as_ptr(),
            vrs.len(),
            out.as_mut_ptr(),
            n,
        );
        if self.check(i, "fmi3GetFloat64", s) == OK {
            assert_finite(&format!("fmi3GetFloat64({vrs:?})"), &out[..n]);
        }
    }

    pub(super) fn set_float64(&mut self, b: &mut Bytes, i: usize) {
        let iface = self.iface_of(b, i);
        let (vrs, n) = self.vrs_and_count(b, i, iface);
        let typical = vrs
            .first()
            .and_then(|&vr| iface.find(vr))
            .map_or(
                1.0,
                |(_, v)| if v.name.contains("torque") { 1.0 } else { 0.5 },
            );
        let values = padded((0..n).map(|_| b.real(typical)).collect(), typical);
        let s = x::fmi3SetFloat64(
            self.component(i),
            vrs.as_ptr(),
            vrs.len(),
            values.as_ptr(),
            n,
        );
        self.check(i, "fmi3SetFloat64", s);
    }

    /// Int32 (law, model, mode_shapes) and Boolean options, got or set.
    pub(super) fn int32_boolean(&mut self, b: &mut Bytes, i: usize) {
        let iface = self.iface_of(b, i);
        let (vrs, n) = self.vrs_and_count(b, i, iface);
        let c = self.component(i);
        match b.u8() % 4 {
            0 => {
                let mut out = vec![0i32; MAX_VECTOR];
                let s = x::fmi3GetInt32(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr(), n);
                self.check(i, "fmi3GetInt32", s);
            }
            1 => {
                let mut values: Vec<i32> = (0..n).map(|_| b.integer()).collect();
                values.resize(MAX_VECTOR, 0);
                let s = x::fmi3SetInt32(c, vrs.as_ptr(), vrs.len(), values.as_ptr(), n);
                self.check(i, "fmi3SetInt32", s);
            }
            2 => {
                let mut out = vec![7u8; MAX_VECTOR];
                let s = x::fmi3GetBoolean(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr(), n);
                if self.check(i, "fmi3GetBoolean", s) == OK {
                    for &v in &out[..n] {
                        assert_flag("fmi3GetBoolean", v);
                    }
                }
            }
            _ => {
                // fmi3Boolean is a C bool: only 0 and 1 are values (a caller's contract).
                let mut values: Vec<u8> = (0..n).map(|_| b.u8() % 2).collect();
                values.resize(MAX_VECTOR, 0);
                let s = x::fmi3SetBoolean(c, vrs.as_ptr(), vrs.len(), values.as_ptr(), n);
                self.check(i, "fmi3SetBoolean", s);
            }
        }
    }

    /// The types no variable of these FMUs has but UInt64 (n_modes) and String: each still
    /// checks its references and counts.
    pub(super) fn other_types(&mut self, b: &mut Bytes, i: usize) {
        let iface = self.iface_of(b, i);
        let (vrs, n) = self.vrs_and_count(b, i, iface);
        let (c, p, nv) = (self.component(i), vrs.as_ptr(), vrs.len());
        let mut buf = [0u64; MAX_VECTOR];
        let (what, s) = match b.u8() % 10 {
            0 => (
                "fmi3GetUInt64",
                x::fmi3GetUInt64(c, p, nv, buf.as_mut_ptr(), n),
            ),
            1 => (
                "fmi3GetFloat32",
                x::fmi3GetFloat32(c, p, nv, buf.as_mut_ptr() as *mut f32, n),
            ),
            2 => (
                "fmi3SetInt8",
                x::fmi3SetInt8(c, p, nv, buf.as_ptr() as *const i8, n),
            ),
            3 => (
                "fmi3GetUInt16",
                x::fmi3GetUInt16(c, p, nv, buf.as_mut_ptr() as *mut u16, n),
            ),
            4 => (
                "fmi3SetInt64",
                x::fmi3SetInt64(c, p, nv, buf.as_ptr() as *const i64, n),
            ),
            5 => (
                "fmi3GetUInt32",
                x::fmi3GetUInt32(c, p, nv, buf.as_mut_ptr() as *mut u32, n),
            ),
            6 => {
                let mut out = [std::ptr::null::<libc::c_char>(); MAX_VECTOR];
                let s = x::fmi3GetString(c, p, nv, out.as_mut_ptr(), n);
                if s == OK {
                    for &q in &out[..n] {
                        assert!(
                            !q.is_null(),
                            "FINDING: fmi3GetString gave NULL after fmi3OK"
                        );
                    }
                }
                ("fmi3GetString", s)
            }
            7 => {
                let text = std::ffi::CString::new("flexarm").unwrap();
                let values = [text.as_ptr(); MAX_VECTOR];
                (
                    "fmi3SetString",
                    x::fmi3SetString(c, p, nv, values.as_ptr(), n),
                )
            }
            8 => {
                let mut sizes = [0usize; MAX_VECTOR];
                let mut out = [std::ptr::null::<u8>(); MAX_VECTOR];
                (
                    "fmi3GetBinary",
                    x::fmi3GetBinary(c, p, nv, sizes.as_mut_ptr(), out.as_mut_ptr(), n),
                )
            }
            _ => {
                let mut flags = [0u8; MAX_VECTOR];
                (
                    "fmi3GetClock",
                    x::fmi3GetClock(c, p, nv, flags.as_mut_ptr()),
                )
            }
        };
        self.check(i, what, s);
    }

    /// The reference of the independent variable (time), if the model has one.
    pub(super) fn time_vr(iface: &Fmi3Interface) -> Option<u32> {
        iface
            .variables
            .iter()
            .find(|v| v.causality == Fmi3Causality::Independent && v.ty == Fmi3Type::Float64)
            .map(|v| v.vr)
    }
}
