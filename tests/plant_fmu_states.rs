//! The FlexibleArm FMU's FMU states: rollback, serialization into another instance, and the handles
//! and bytes it refuses.

use flexarm_fmu::interface::flexible_arm::{vr, INTERFACE};
use flexarm_fmu::test_kit::fmi2::*;
use std::ptr::null_mut;

fn serialize(fmu: &Fmu) -> Vec<libc::c_char> {
    let mut state = null_mut();
    assert_eq!(fmi2GetFMUstate(fmu.c, &mut state), OK);
    let mut size = 0;
    assert_eq!(fmi2SerializedFMUstateSize(fmu.c, state, &mut size), OK);
    let mut bytes = vec![0 as libc::c_char; size];
    assert_eq!(
        fmi2SerializeFMUstate(fmu.c, state, bytes.as_mut_ptr(), size),
        OK
    );
    bytes
}

#[test]
fn fmu_state_rollback_continues_bit_identically() {
    let fmu = Fmu::plant();
    fmu.initialize();
    fmu.run_torque(0.0, 1e-3, 300, |t| 5.0 * (7.0 * t).sin());
    let mut state = null_mut();
    assert_eq!(fmi2GetFMUstate(fmu.c, &mut state), OK);
    fmu.run_torque(0.3, 1e-3, 200, |_| -3.0);
    let first = fmu.reals(INTERFACE.states);
    assert_eq!(fmi2SetFMUstate(fmu.c, state), OK);
    assert_eq!(fmu.get_real(vr::TIME), 0.3);
    fmu.run_torque(0.3, 1e-3, 200, |_| -3.0);
    assert_eq!(fmu.reals(INTERFACE.states), first);
    let freed = state;
    assert_eq!(fmi2FreeFMUstate(fmu.c, &mut state), OK);
    assert!(state.is_null());
    // A freed state is gone; using it is an error, not a crash.
    assert_eq!(fmi2SetFMUstate(fmu.c, freed), ERROR);
}

#[test]
fn serialized_state_restores_in_another_instance_bit_identically() {
    let a = Fmu::plant();
    a.initialize();
    a.run_torque(0.0, 1e-3, 250, |t| 4.0 * (3.0 * t).cos());
    let mut state = null_mut();
    assert_eq!(fmi2GetFMUstate(a.c, &mut state), OK);
    let mut size = 0;
    assert_eq!(fmi2SerializedFMUstateSize(a.c, state, &mut size), OK);
    let mut bytes = vec![0 as libc::c_char; size];
    assert_eq!(
        fmi2SerializeFMUstate(a.c, state, bytes.as_mut_ptr(), size),
        OK
    );

    let b = Fmu::plant();
    let mut restored = null_mut();
    assert_eq!(
        fmi2DeSerializeFMUstate(b.c, bytes.as_ptr(), size, &mut restored),
        OK,
        "{:?}",
        b.messages()
    );
    assert_eq!(fmi2SetFMUstate(b.c, restored), OK);
    a.run_torque(0.25, 1e-3, 100, |_| 1.0);
    b.run_torque(0.25, 1e-3, 100, |_| 1.0);
    assert_eq!(a.reals(INTERFACE.states), b.reals(INTERFACE.states));

    // Corrupt, truncated and foreign bytes are errors.
    for spoil in 0..3 {
        let c = Fmu::plant();
        let mut bad = bytes.clone();
        match spoil {
            0 => bad[size / 2] ^= 1,
            1 => bad.truncate(size - 3),
            _ => bad = vec![7; 64],
        }
        let mut s = null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(c.c, bad.as_ptr(), bad.len(), &mut s),
            ERROR
        );
        assert!(s.is_null());
    }
}

/// Regression: a state whose machine state was edited (checksum recomputed) to claim
/// StepComplete for an arm never initialized is refused, so fmi2DoStep cannot panic (fmi2Fatal).
#[test]
fn a_crafted_state_that_contradicts_itself_is_refused() {
    let fmu = Fmu::plant();
    let mut bytes: Vec<u8> = serialize(&fmu).iter().map(|&b| b as u8).collect();
    let tag = 4 + 4 + 4 + INTERFACE.guid.len();
    assert_eq!(bytes[tag], 0, "Instantiated");
    bytes[tag] = 2; // StepComplete
    let body = bytes.len() - 8;
    let sum = bytes[..body]
        .iter()
        .fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
            (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
        });
    bytes[body..].copy_from_slice(&sum.to_le_bytes());
    let other = Fmu::plant();
    let mut s = null_mut();
    let raw: Vec<libc::c_char> = bytes.iter().map(|&b| b as libc::c_char).collect();
    assert_eq!(
        fmi2DeSerializeFMUstate(other.c, raw.as_ptr(), raw.len(), &mut s),
        ERROR
    );
    assert!(
        other.last_message().contains("does not fit"),
        "{}",
        other.last_message()
    );
}

/// Regression: instance B must refuse A's handle, not restore a state of its own that happens to
/// carry the same number.
#[test]
fn an_fmu_state_of_another_instance_is_refused() {
    let (a, b) = (Fmu::plant(), Fmu::plant());
    let (mut sa, mut sb) = (null_mut(), null_mut());
    assert_eq!(fmi2GetFMUstate(a.c, &mut sa), OK);
    assert_eq!(fmi2GetFMUstate(b.c, &mut sb), OK);
    assert_ne!(sa, sb);
    assert_eq!(fmi2SetFMUstate(b.c, sa), ERROR);
    assert!(b.last_message().contains("not made by this instance"));
}

/// Regression: fmi2DeSerializeFMUstate with a non-NULL state reuses it (no new state, no leak).
#[test]
fn deserializing_into_an_existing_state_reuses_it() {
    let fmu = Fmu::plant();
    fmu.initialize();
    let bytes = serialize(&fmu);
    let mut state = null_mut();
    assert_eq!(fmi2GetFMUstate(fmu.c, &mut state), OK);
    let before = state;
    assert_eq!(
        fmi2DeSerializeFMUstate(fmu.c, bytes.as_ptr(), bytes.len(), &mut state),
        OK
    );
    assert_eq!(state, before);
}

/// fmi2GetFMUstate and fmi2DeSerializeFMUstate with an existing handle overwrite what it holds
/// (2.1.8): restoring the handle afterwards gives the newer state, not the one first stored.
#[test]
fn an_existing_fmu_state_handle_is_overwritten() {
    let fmu = Fmu::plant();
    fmu.initialize();
    fmu.run_torque(0.0, 1e-3, 100, |_| 2.0);
    let mut handle = null_mut();
    assert_eq!(fmi2GetFMUstate(fmu.c, &mut handle), OK);
    fmu.run_torque(0.1, 1e-3, 100, |_| 2.0);
    let at_02 = fmu.reals(INTERFACE.states);
    let kept = handle;
    assert_eq!(fmi2GetFMUstate(fmu.c, &mut handle), OK);
    assert_eq!(handle, kept);
    fmu.run_torque(0.2, 1e-3, 100, |_| -4.0);
    assert_eq!(fmi2SetFMUstate(fmu.c, handle), OK);
    assert_eq!(fmu.get_real(vr::TIME), 0.2);
    assert_eq!(fmu.reals(INTERFACE.states), at_02);
    // The same through deserialization: the bytes of t = 0.3 land in the t = 0.2 handle.
    let t_03 = fmu.run_torque(0.2, 1e-3, 100, |_| -4.0);
    let at_03 = fmu.reals(INTERFACE.states);
    let bytes = serialize(&fmu);
    assert_eq!(
        fmi2DeSerializeFMUstate(fmu.c, bytes.as_ptr(), bytes.len(), &mut handle),
        OK
    );
    assert_eq!(handle, kept);
    fmu.run_torque(t_03, 1e-3, 50, |_| 1.0);
    assert_eq!(fmi2SetFMUstate(fmu.c, handle), OK);
    assert_eq!(fmu.get_real(vr::TIME), t_03);
    assert_eq!(fmu.reals(INTERFACE.states), at_03);
}
