//! An FMU state serialized (fmi2SerializeFMUstate) and read into a fresh instance is the same
//! instance: every variable equal to the last bit, and from there the same future without
//! setting anything again (the torque input held from the state), down to the validity breaches
//! reported and the step that is refused.

use flexarm_fmu::interface::flexible_arm::{vr, INTERFACE};
use flexarm_fmu::interface::{BaseType, Interface};
use flexarm_fmu::test_kit::fmi2::*;
use std::ptr::null_mut;

/// Every Real, Integer and Boolean variable: (name, status, value bits).
fn every_variable(fmu: &Fmu, interface: &Interface) -> Vec<(&'static str, i32, u64)> {
    let mut out = Vec::new();
    for v in interface.variables {
        let (status, bits) = match v.ty.base() {
            BaseType::Real => {
                let mut x = f64::NAN;
                (fmi2GetReal(fmu.c, &v.vr, 1, &mut x), x.to_bits())
            }
            BaseType::Integer => {
                let mut x = 0;
                (fmi2GetInteger(fmu.c, &v.vr, 1, &mut x), x as u64)
            }
            BaseType::Boolean => {
                let mut x = 0;
                (fmi2GetBoolean(fmu.c, &v.vr, 1, &mut x), x as u64)
            }
            BaseType::String => continue,
        };
        out.push((v.name, status, bits));
    }
    out
}

/// The instance's state, serialized, read into a fresh instance of the same FMU.
fn copy_into_fresh(fmu: &Fmu, fmu_type: i32) -> Fmu {
    let mut state = null_mut();
    assert_eq!(fmi2GetFMUstate(fmu.c, &mut state), OK);
    let mut size = 0;
    assert_eq!(fmi2SerializedFMUstateSize(fmu.c, state, &mut size), OK);
    let mut bytes = vec![0 as libc::c_char; size];
    assert_eq!(
        fmi2SerializeFMUstate(fmu.c, state, bytes.as_mut_ptr(), size),
        OK
    );
    assert_eq!(fmi2FreeFMUstate(fmu.c, &mut state), OK);
    let fresh = Fmu::instantiate_with("fresh", fmu_type, INTERFACE.guid).unwrap();
    let mut read = null_mut();
    assert_eq!(
        fmi2DeSerializeFMUstate(fresh.c, bytes.as_ptr(), size, &mut read),
        OK,
        "{:?}",
        fresh.messages()
    );
    assert_eq!(fmi2SetFMUstate(fresh.c, read), OK);
    assert_eq!(fmi2FreeFMUstate(fresh.c, &mut read), OK);
    fresh
}

/// The paper's equations on a light hub under 1 N m (created_energy at 0.368 s, hub_speed from
/// 0.72 s on and off, the state exploding at 0.758 s): copied at `at`, the original and the copy
/// step on side by side with nothing set, and agree on every status, variable and message.
fn same_future_from(at: f64) -> usize {
    let h = 1e-3;
    let fmu = Fmu::instantiate(INTERFACE.guid).unwrap();
    assert_eq!(fmu.set_integer(vr::MODEL, 1), OK);
    assert_eq!(fmu.set_real(vr::J_H, 0.0), OK);
    fmu.initialize();
    let steps = (at / h).round() as usize;
    for k in 0..steps {
        assert_eq!(fmu.set_real(vr::TORQUE, 1.0), OK);
        assert_eq!(fmu.step(k as f64 * h, h), OK);
    }
    let copy = copy_into_fresh(&fmu, 1);
    assert_eq!(
        every_variable(&copy, &INTERFACE),
        every_variable(&fmu, &INTERFACE),
        "at t = {at}"
    );
    let (before, ours) = (fmu.messages().len(), copy.messages().len());
    let mut k = steps;
    loop {
        let t = k as f64 * h;
        let (a, b) = (fmu.step(t, h), copy.step(t, h));
        assert_eq!(a, b, "from {at}: step at {t}");
        let theirs: Vec<String> = fmu.messages().into_iter().skip(before).collect();
        let mine: Vec<String> = copy.messages().into_iter().skip(ours).collect();
        assert_eq!(mine, theirs, "from {at}: messages up to {t}");
        if a != OK {
            return theirs.len();
        }
        assert_eq!(
            every_variable(&copy, &INTERFACE),
            every_variable(&fmu, &INTERFACE),
            "from {at}: at {}",
            t + h
        );
        k += 1;
        assert!(k < 2000, "no failure by 2 s");
    }
}

#[test]
fn a_copied_state_has_the_same_variables_and_the_same_future() {
    // Before the first breach: the energy record decides when created_energy is entered.
    assert!(same_future_from(0.3) >= 3);
    // Inside it: the breaches in force are not reported again.
    assert!(same_future_from(0.5) >= 2);
    // After hub_speed was entered and left again.
    assert!(same_future_from(0.73) >= 1);
}

/// Model Exchange too: the copy in Continuous-Time Mode answers every variable and the
/// derivatives alike, and reports a breach entered at the next completed step just once each.
#[test]
fn a_copied_model_exchange_state_is_the_same_instance() {
    let fmu = Fmu::instantiate_me(INTERFACE.guid).unwrap();
    assert_eq!(fmu.set_integer(vr::MODEL, 1), OK);
    fmu.start_continuous_time();
    assert_eq!(fmi2SetTime(fmu.c, 0.25), OK);
    assert_eq!(fmu.set_states(&[0.3, 0.01, -0.002, 25.0, 0.2, 0.1]), OK);
    assert_eq!(fmu.set_real(vr::TORQUE, 3.5), OK);
    let (mut event, mut terminate) = (0, 0);
    assert_eq!(
        fmi2CompletedIntegratorStep(fmu.c, 1, &mut event, &mut terminate),
        OK
    );
    assert_eq!(fmu.soft_breaches(), ["hub_speed"]);
    let copy = copy_into_fresh(&fmu, 0);
    assert_eq!(
        every_variable(&copy, &INTERFACE),
        every_variable(&fmu, &INTERFACE)
    );
    assert_eq!(copy.derivatives(6), fmu.derivatives(6));
    for f in [&fmu, &copy] {
        assert_eq!(fmi2SetTime(f.c, 0.26), OK);
        assert_eq!(f.set_states(&[0.3, 0.2, 0.0, 25.0, 0.0, 0.0]), OK);
        assert_eq!(
            fmi2CompletedIntegratorStep(f.c, 1, &mut event, &mut terminate),
            OK
        );
    }
    assert_eq!(fmu.soft_breaches(), ["hub_speed", "small_deflection"]);
    assert_eq!(copy.soft_breaches(), ["small_deflection"]);
}
