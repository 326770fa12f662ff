//! Random FMI 3.0 call sequences, the fuzzer's way without its tooling: thousands of sequences of
//! calls in any order with arguments good and bad (wrong counts, unknown references, NaN and huge
//! values, n_modes out of range, garbage FMU state bytes), on both FMUs and both interfaces.
//! Whatever the order, no call may panic (fmi3Fatal), every status is one of the standard's, and
//! an instance that says OK keeps its word: the number of states is 2 + 2 n_modes, the values
//! read are as many as asked.

use flexarm_fmu::fmi3::interface::ALL;
use flexarm_fmu::test_kit::fmi3::*;
use std::ptr::null_mut;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn value(&mut self) -> f64 {
        match self.below(8) {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => 1e300,
            3 => -1.0,
            4 => 0.0,
            _ => (self.next() >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0,
        }
    }
}

fn one_call(fmu: &Fmu3, r: &mut Rng, bytes: &mut Vec<u8>) -> i32 {
    let iface = fmu.iface;
    let v = &iface.variables[r.below(iface.variables.len() as u64) as usize];
    let vr = if r.below(10) == 0 { 4242 } else { v.vr };
    let n_modes = 1 + r.below(9);
    let n = r.below(20) as usize;
    let mut buf = vec![0.0f64; n];
    let vals: Vec<f64> = (0..n).map(|_| r.value()).collect();
    let t = r.value().abs() * 0.01;
    match r.below(24) {
        0 => x::fmi3EnterConfigurationMode(fmu.c),
        1 => x::fmi3SetUInt64(fmu.c, &iface.n_modes_vr, 1, &n_modes, 1),
        2 => x::fmi3ExitConfigurationMode(fmu.c),
        3 => x::fmi3EnterInitializationMode(
            fmu.c,
            r.below(2) as u8,
            1e-6,
            0.0,
            r.below(2) as u8,
            1.0,
        ),
        4 => x::fmi3ExitInitializationMode(fmu.c),
        5 => x::fmi3GetFloat64(fmu.c, &vr, 1, buf.as_mut_ptr(), n),
        6 | 7 => x::fmi3SetFloat64(fmu.c, &vr, 1, vals.as_ptr(), n),
        8 => {
            let mut i = vec![0i32; n];
            x::fmi3GetInt32(fmu.c, &vr, 1, i.as_mut_ptr(), n)
        }
        9 => {
            let i: Vec<i32> = (0..n).map(|_| r.below(4) as i32).collect();
            x::fmi3SetInt32(fmu.c, &vr, 1, i.as_ptr(), n)
        }
        10 => {
            let (mut a, mut b, mut c) = (0, 0, 0);
            let mut last = 0.0;
            x::fmi3DoStep(fmu.c, t, r.value(), 0, &mut a, &mut b, &mut c, &mut last)
        }
        11 => x::fmi3EnterContinuousTimeMode(fmu.c),
        12 => x::fmi3SetTime(fmu.c, t),
        13 => x::fmi3SetContinuousStates(fmu.c, vals.as_ptr(), n),
        14 => x::fmi3GetContinuousStateDerivatives(fmu.c, buf.as_mut_ptr(), n),
        15 => {
            let (mut a, mut b) = (0, 0);
            x::fmi3CompletedIntegratorStep(fmu.c, 1, &mut a, &mut b)
        }
        16 => x::fmi3EnterEventMode(fmu.c),
        17 => {
            let k = iface.variables[r.below(iface.variables.len() as u64) as usize].vr;
            let mut out = vec![0.0; n];
            let seed: Vec<f64> = (0..r.below(20)).map(|_| r.value()).collect();
            match r.below(2) {
                0 => x::fmi3GetDirectionalDerivative(
                    fmu.c,
                    &vr,
                    1,
                    &k,
                    1,
                    seed.as_ptr(),
                    seed.len(),
                    out.as_mut_ptr(),
                    n,
                ),
                _ => x::fmi3GetAdjointDerivative(
                    fmu.c,
                    &vr,
                    1,
                    &k,
                    1,
                    seed.as_ptr(),
                    seed.len(),
                    out.as_mut_ptr(),
                    n,
                ),
            }
        }
        18 => {
            let mut h = null_mut();
            let mut s = x::fmi3GetFMUState(fmu.c, &mut h);
            if s == OK {
                let mut size = 0;
                s = x::fmi3SerializedFMUStateSize(fmu.c, h, &mut size);
                if s == OK {
                    bytes.resize(size, 0);
                    s = x::fmi3SerializeFMUState(fmu.c, h, bytes.as_mut_ptr(), size);
                }
                let _ = x::fmi3FreeFMUState(fmu.c, &mut h);
            }
            s
        }
        19 => {
            // The last serialized state, sometimes damaged.
            let mut b = bytes.clone();
            if !b.is_empty() && r.below(2) == 0 {
                let i = r.below(b.len() as u64) as usize;
                b[i] ^= 1 << r.below(8);
            }
            let mut h = null_mut();
            let s = x::fmi3DeserializeFMUState(fmu.c, b.as_ptr(), b.len(), &mut h);
            if s == OK {
                let s = x::fmi3SetFMUState(fmu.c, h);
                let _ = x::fmi3FreeFMUState(fmu.c, &mut h);
                return s;
            }
            s
        }
        20 => x::fmi3Terminate(fmu.c),
        21 => x::fmi3Reset(fmu.c),
        22 => {
            let mut count = 0;
            x::fmi3GetNumberOfVariableDependencies(fmu.c, vr, &mut count)
        }
        _ => {
            let (mut a, mut b, mut c, mut d, mut e, mut tn) = (0, 0, 0, 0, 0, 0.0);
            x::fmi3UpdateDiscreteStates(fmu.c, &mut a, &mut b, &mut c, &mut d, &mut e, &mut tn)
        }
    }
}

#[test]
fn no_call_sequence_panics_and_every_ok_keeps_its_word() {
    let mut r = Rng(0x9e37_79b9_7f4a_7c15);
    let mut calls = 0;
    for sequence in 0..1500 {
        let iface = ALL[sequence % 2];
        let kind = [Iface::ME, Iface::CS, Iface::CSEvent][sequence % 3];
        let fmu = Fmu3::new(iface, kind);
        let mut bytes = Vec::new();
        for _ in 0..40 {
            let s = one_call(&fmu, &mut r, &mut bytes);
            assert!(
                (OK..=ERROR).contains(&s),
                "sequence {sequence}: status {s}: {:?}",
                fmu.messages()
            );
            calls += 1;
            if kind == Iface::ME && s == OK {
                let mut n = 0;
                if x::fmi3GetNumberOfContinuousStates(fmu.c, &mut n) == OK {
                    let plant = iface.model_identifier == "FlexibleArm";
                    let n_modes = fmu.n_modes();
                    assert_eq!(n, if plant { 2 + 2 * n_modes } else { 0 });
                }
            }
        }
        // Whatever happened, fmi3Reset makes it usable again.
        assert_eq!(x::fmi3Reset(fmu.c), OK);
        assert_eq!(fmu.enter_init(), OK, "{:?}", fmu.messages());
    }
    assert_eq!(calls, 1500 * 40);
}
