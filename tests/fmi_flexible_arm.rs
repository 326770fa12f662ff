//! The FlexibleArm FMU called in-process through its exported C functions.

use flexarm_fmu::interface::flexible_arm::{vr, INTERFACE};
use flexarm_fmu::interface::{BaseType, Causality, VarType, Variability};
use flexarm_fmu::test_kit::fmi2::*;
use std::ptr::null_mut;

fn plant() -> Fmu {
    Fmu::instantiate(INTERFACE.guid).expect("the plant instantiates")
}

const STATE: [u32; 6] = [
    vr::THETA,
    vr::DELTA_1,
    vr::DELTA_2,
    vr::THETA_DOT,
    vr::DELTA_DOT_1,
    vr::DELTA_DOT_2,
];

fn run(fmu: &Fmu, t0: f64, h: f64, steps: usize, torque: impl Fn(f64) -> f64) -> f64 {
    let mut t = t0;
    for i in 0..steps {
        assert_eq!(fmu.set_real(vr::TORQUE, torque(t)), OK);
        assert_eq!(fmu.step(t, h), OK, "{:?}", fmu.messages());
        t = t0 + (i + 1) as f64 * h;
    }
    t
}

#[test]
fn a_wrong_guid_is_refused_with_a_reason() {
    assert!(Fmu::instantiate("{00000000-0000-0000-0000-000000000000}").is_none());
    let log: Box<Log> = Box::default();
    let cb = callbacks(&log);
    let c = fmi2Instantiate(
        c"x".as_ptr(),
        1,
        c"{bad}".as_ptr(),
        c"file:///".as_ptr(),
        &*cb,
        0,
        0,
    );
    assert!(c.is_null());
    let messages = log.entries();
    assert!(
        messages[0]
            .message
            .contains("fmuGUID {bad} matches no model"),
        "{messages:?}"
    );
}

#[test]
fn unknown_fmu_types_and_empty_names_are_refused() {
    assert!(Fmu::instantiate_with("test", 0, INTERFACE.guid).is_some());
    assert!(Fmu::instantiate_with("test", 2, INTERFACE.guid).is_none());
    assert!(Fmu::instantiate_with("", 1, INTERFACE.guid).is_none());
}

#[test]
fn the_logger_gets_the_component_environment_and_a_copied_instance_name() {
    // instantiate_with drops its CString of the name right after fmi2Instantiate, so the name
    // the logger gets can only be the FMU's own copy.
    let fmu = Fmu::instantiate_with("arm #7 (100% test)", 1, INTERFACE.guid).unwrap();
    // An error message can only have reached our Log through componentEnvironment.
    assert_eq!(fmu.set_real(vr::THETA, 1.0), ERROR);
    let log = fmu.log.entries();
    assert_eq!(log[0].status, ERROR);
    assert_eq!(log[0].category, "logStatusError");
    assert_eq!(log[0].instance, "arm #7 (100% test)");
    assert!(
        log[0].message.contains("theta is calculated by the FMU"),
        "{log:?}"
    );
    // Another instance says its own name.
    let other = Fmu::instantiate_with("second", 1, INTERFACE.guid).unwrap();
    assert_eq!(other.set_real(vr::THETA, 1.0), ERROR);
    assert_eq!(other.log.entries()[0].instance, "second");
}

#[test]
fn open_loop_constant_torque_matches_the_momentum_balance() {
    let fmu = plant();
    fmu.initialize();
    let t = run(&fmu, 0.0, 1e-3, 1500, |_| 2.0);
    assert_eq!(fmu.get_real(vr::TIME), t);
    // d(angular momentum)/dt = T exactly, whatever the beam does.
    assert!((fmu.get_real(vr::ANGULAR_MOMENTUM) - 2.0 * 1.5).abs() < 1e-8);
    assert!(
        fmu.get_real(vr::DELTA_1) < 0.0,
        "the beam lags behind an accelerating hub"
    );
}

#[test]
fn tip_outputs_are_consistent() {
    let fmu = plant();
    fmu.initialize();
    run(&fmu, 0.0, 1e-3, 500, |t| if t < 0.2 { 10.0 } else { -10.0 });
    let [theta, d1, d2, x, y, w] = fmu.reals(&[
        vr::THETA,
        vr::DELTA_1,
        vr::DELTA_2,
        vr::TIP_X,
        vr::TIP_Y,
        vr::TIP_DEFLECTION,
    ])[..] else {
        unreachable!()
    };
    let w_expected = 1.600_224_319_4 * d1 - 0.525_114_738_5 * d2;
    assert!((w - w_expected).abs() < 1e-9 * w.abs().max(1e-6));
    assert!((x - (1.2 * theta.cos() - w * theta.sin())).abs() < 1e-12);
    assert!((y - (1.2 * theta.sin() + w * theta.cos())).abs() < 1e-12);
}

#[test]
fn a_non_finite_torque_is_discarded_and_changes_nothing() {
    let fmu = plant();
    fmu.initialize();
    run(&fmu, 0.0, 1e-3, 100, |_| 1.0);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(fmu.set_real(vr::TORQUE, bad), DISCARD);
        assert_eq!(fmu.get_real(vr::TORQUE), 1.0);
    }
    // Still usable: the next step is the one the old torque gives.
    let reference = plant();
    reference.initialize();
    run(&reference, 0.0, 1e-3, 101, |_| 1.0);
    assert_eq!(fmu.step(0.1, 1e-3), OK);
    assert_eq!(fmu.reals(&STATE), reference.reals(&STATE));
}

#[test]
fn bad_parameters_are_errors_that_name_the_parameter() {
    let cases = [
        (vr::M_BEAM, 0.0, "m_beam"),
        (vr::L, -1.0, "L"),
        (vr::EI, f64::NAN, "EI"),
        (vr::J_H, -1.0, "J_h"),
        (vr::J_PAYLOAD, f64::INFINITY, "J_payload"),
        (vr::M_PAYLOAD, -0.1, "m_payload"),
    ];
    for (r, v, name) in cases {
        let fmu = plant();
        assert_eq!(fmu.set_real(r, v), ERROR, "{name}");
        assert!(
            fmu.last_message().contains(&format!("parameter {name} = ")),
            "{}",
            fmu.last_message()
        );
        // The standard's remedy after fmi2Error: fmi2Reset, and the defaults are back.
        assert_eq!(fmi2Reset(fmu.c), OK);
        fmu.initialize();
        assert_eq!(fmu.reals(&[vr::THETA])[0], 0.0);
    }
    // A combination is checked when the parameters are final.
    let fmu = plant();
    assert_eq!(fmu.set_real(vr::A_2, 1.42), OK);
    assert_eq!(fmu.setup(None, 0.0, None), OK);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), ERROR);
    assert!(
        fmu.last_message().contains("a[2]"),
        "{}",
        fmu.last_message()
    );
}

#[test]
fn the_model_parameter_is_an_integer_option() {
    let fmu = plant();
    assert_eq!(fmu.set_integer(vr::MODEL, 3), ERROR);
    assert!(fmu
        .last_message()
        .contains("model = 3 is not one of its values (1 = paper, 2 = full)"));
    let fmu = plant();
    assert_eq!(fmu.set_integer(vr::MODEL, 2), OK);
    fmu.initialize();
    run(&fmu, 0.0, 1e-3, 200, |_| 5.0);
    let e = fmu.get_real(vr::ENERGY);
    run(&fmu, 0.2, 1e-3, 300, |_| 0.0);
    assert!(
        (fmu.get_real(vr::ENERGY) - e).abs() < 1e-6 * e,
        "the full model conserves energy"
    );
}

#[test]
fn fmu_state_rollback_continues_bit_identically() {
    let fmu = plant();
    fmu.initialize();
    run(&fmu, 0.0, 1e-3, 300, |t| 5.0 * (7.0 * t).sin());
    let mut state = null_mut();
    assert_eq!(fmi2GetFMUstate(fmu.c, &mut state), OK);
    run(&fmu, 0.3, 1e-3, 200, |_| -3.0);
    let first = fmu.reals(&STATE);
    assert_eq!(fmi2SetFMUstate(fmu.c, state), OK);
    assert_eq!(fmu.get_real(vr::TIME), 0.3);
    run(&fmu, 0.3, 1e-3, 200, |_| -3.0);
    assert_eq!(fmu.reals(&STATE), first);
    let freed = state;
    assert_eq!(fmi2FreeFMUstate(fmu.c, &mut state), OK);
    assert!(state.is_null());
    // A freed state is gone; using it is an error, not a crash.
    assert_eq!(fmi2SetFMUstate(fmu.c, freed), ERROR);
}

#[test]
fn serialized_state_restores_in_another_instance_bit_identically() {
    let a = plant();
    a.initialize();
    run(&a, 0.0, 1e-3, 250, |t| 4.0 * (3.0 * t).cos());
    let mut state = null_mut();
    assert_eq!(fmi2GetFMUstate(a.c, &mut state), OK);
    let mut size = 0;
    assert_eq!(fmi2SerializedFMUstateSize(a.c, state, &mut size), OK);
    let mut bytes = vec![0 as libc::c_char; size];
    assert_eq!(
        fmi2SerializeFMUstate(a.c, state, bytes.as_mut_ptr(), size),
        OK
    );

    let b = plant();
    let mut restored = null_mut();
    assert_eq!(
        fmi2DeSerializeFMUstate(b.c, bytes.as_ptr(), size, &mut restored),
        OK,
        "{:?}",
        b.messages()
    );
    assert_eq!(fmi2SetFMUstate(b.c, restored), OK);
    run(&a, 0.25, 1e-3, 100, |_| 1.0);
    run(&b, 0.25, 1e-3, 100, |_| 1.0);
    assert_eq!(a.reals(&STATE), b.reals(&STATE));

    // Corrupt, truncated and foreign bytes are errors.
    for spoil in 0..3 {
        let c = plant();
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

#[test]
fn variable_communication_steps_and_exact_landing() {
    let fmu = plant();
    fmu.initialize();
    let mut t = 0.0;
    for h in [1e-3, 3e-4, 2e-6, 0.05, 1e-3].iter().cycle().take(200) {
        assert_eq!(fmu.set_real(vr::TORQUE, 1.0), OK);
        assert_eq!(fmu.step(t, *h), OK);
        t += h;
        assert_eq!(fmu.get_real(vr::TIME), t);
    }
    // A master that is off by more than round-off is told so.
    assert_eq!(fmu.step(t + 1e-3, 1e-3), ERROR);
    assert!(fmu.last_message().contains("currentCommunicationPoint"));
}

#[test]
fn stepping_past_the_stop_time_is_an_error() {
    let fmu = plant();
    assert_eq!(fmu.setup(None, 0.0, Some(0.01)), OK);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
    assert_eq!(fmu.step(0.0, 0.01), OK);
    assert_eq!(fmu.step(0.01, 0.01), ERROR);
    assert!(fmu.last_message().contains("stopTime"));
}

/// One source of truth: every variable of the modelDescription reaches the model through the
/// generated table, and the GUID is the hash of the XML text.
#[test]
fn the_interface_and_the_model_cannot_drift_apart() {
    let fmu = plant();
    for v in INTERFACE.variables {
        if v.causality == Causality::Parameter {
            let s = match v.ty {
                VarType::Real => fmu.set_real(
                    v.vr,
                    match v.start {
                        Some(flexarm_fmu::interface::Start::Number(x)) => x,
                        _ => unreachable!(),
                    },
                ),
                VarType::Boolean => fmi2SetBoolean(fmu.c, &v.vr, 1, &1),
                _ => fmu.set_integer(v.vr, 1),
            };
            assert_eq!(s, OK, "{} is not settable: {:?}", v.name, fmu.messages());
        }
    }
    fmu.initialize();
    assert_eq!(fmu.step(0.0, 1e-3), OK);
    for v in INTERFACE.variables {
        let status = match v.ty.base() {
            BaseType::Real => fmi2GetReal(fmu.c, &v.vr, 1, &mut 0.0),
            BaseType::Integer => fmi2GetInteger(fmu.c, &v.vr, 1, &mut 0),
            BaseType::Boolean => fmi2GetBoolean(fmu.c, &v.vr, 1, &mut 0),
            BaseType::String => unreachable!("FlexibleArm has no String variables"),
        };
        assert_eq!(
            status,
            OK,
            "{} is not readable: {:?}",
            v.name,
            fmu.messages()
        );
    }
    assert!(INTERFACE
        .variables
        .iter()
        .all(|v| v.causality != Causality::Parameter || v.variability == Variability::Fixed));

    let source = std::fs::read_to_string("modelDescription/FlexibleArm.xml").unwrap();
    assert_eq!(
        INTERFACE.model_description,
        source.replace("@GUID@", INTERFACE.guid)
    );
    let fnv = |offset: u64| {
        source
            .bytes()
            .fold(offset, |h, b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3))
    };
    let (a, b) = (fnv(0xcbf2_9ce4_8422_2325), fnv(0x6c62_272e_07bb_0142));
    assert!(
        INTERFACE.guid.starts_with(&format!("{{{:08x}-", a >> 32))
            && INTERFACE
                .guid
                .ends_with(&format!("{:012x}}}", b & 0xffff_ffff_ffff))
    );
}

#[test]
fn many_instances_in_threads_match_serial_runs() {
    let serial: Vec<Vec<f64>> = (0..4)
        .map(|k| {
            let fmu = plant();
            fmu.initialize();
            run(&fmu, 0.0, 1e-3, 300, move |t| k as f64 * (5.0 * t).sin());
            fmu.reals(&STATE)
        })
        .collect();
    let threads: Vec<_> = (0..4)
        .map(|k| {
            std::thread::spawn(move || {
                let fmu = plant();
                fmu.initialize();
                run(&fmu, 0.0, 1e-3, 300, move |t| k as f64 * (5.0 * t).sin());
                fmu.reals(&STATE)
            })
        })
        .collect();
    for (k, t) in threads.into_iter().enumerate() {
        assert_eq!(t.join().unwrap(), serial[k]);
    }
}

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

/// Regression: a state whose machine state was edited (checksum recomputed) to claim
/// StepComplete for an arm never initialized is refused, so fmi2DoStep cannot panic (fmi2Fatal).
#[test]
fn a_crafted_state_that_contradicts_itself_is_refused() {
    let fmu = plant();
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
    let other = plant();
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
    let (a, b) = (plant(), plant());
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
    let fmu = plant();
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

/// Regression: [J_h = 5, m_beam = -1] in one call sets neither (not J_h before refusing m_beam).
#[test]
fn a_call_with_one_bad_value_sets_none() {
    let fmu = plant();
    let refs = [vr::J_H, vr::M_BEAM];
    let values = [5.0, -1.0];
    assert_eq!(fmi2SetReal(fmu.c, refs.as_ptr(), 2, values.as_ptr()), ERROR);
    // Values read in the Error state are for debugging, and show nothing was set.
    assert_eq!(fmu.get_real(vr::J_H), 2.0);
}

/// fmpy sets the start values of inputs in Instantiated (4.2.4 lists only exact/approx
/// variables there): accepted, so simulate_fmu(start_values={"torque": ...}) works.
#[test]
fn inputs_can_be_set_before_initialization() {
    let fmu = plant();
    assert_eq!(fmu.set_real(vr::TORQUE, 0.5), OK);
    fmu.initialize();
    assert_eq!(fmu.get_real(vr::TORQUE), 0.5);
}

/// fmi2GetFMUstate and fmi2DeSerializeFMUstate with an existing handle overwrite what it holds
/// (2.1.8): restoring the handle afterwards gives the newer state, not the one first stored.
#[test]
fn an_existing_fmu_state_handle_is_overwritten() {
    let fmu = plant();
    fmu.initialize();
    run(&fmu, 0.0, 1e-3, 100, |_| 2.0);
    let mut handle = null_mut();
    assert_eq!(fmi2GetFMUstate(fmu.c, &mut handle), OK);
    run(&fmu, 0.1, 1e-3, 100, |_| 2.0);
    let at_02 = fmu.reals(&STATE);
    let kept = handle;
    assert_eq!(fmi2GetFMUstate(fmu.c, &mut handle), OK);
    assert_eq!(handle, kept);
    run(&fmu, 0.2, 1e-3, 100, |_| -4.0);
    assert_eq!(fmi2SetFMUstate(fmu.c, handle), OK);
    assert_eq!(fmu.get_real(vr::TIME), 0.2);
    assert_eq!(fmu.reals(&STATE), at_02);
    // The same through deserialization: the bytes of t = 0.3 land in the t = 0.2 handle.
    let t_03 = run(&fmu, 0.2, 1e-3, 100, |_| -4.0);
    let at_03 = fmu.reals(&STATE);
    let bytes = serialize(&fmu);
    assert_eq!(
        fmi2DeSerializeFMUstate(fmu.c, bytes.as_ptr(), bytes.len(), &mut handle),
        OK
    );
    assert_eq!(handle, kept);
    run(&fmu, t_03, 1e-3, 50, |_| 1.0);
    assert_eq!(fmi2SetFMUstate(fmu.c, handle), OK);
    assert_eq!(fmu.get_real(vr::TIME), t_03);
    assert_eq!(fmu.reals(&STATE), at_03);
}

/// The tolerance of fmi2SetupExperiment reaches the integrator: a loose one moves the result
/// by far more than a tight one does against a tighter still.
#[test]
fn the_experiment_tolerance_reaches_the_integrator() {
    let end_state = |tolerance: Option<f64>| {
        let fmu = plant();
        assert_eq!(fmu.setup(tolerance, 0.0, None), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
        run(&fmu, 0.0, 0.05, 20, |t| if t < 0.2 { 20.0 } else { 0.0 });
        fmu.get_real(vr::DELTA_1)
    };
    let (loose, default, tight, tighter) = (
        end_state(Some(1e-3)),
        end_state(None),
        end_state(Some(1e-10)),
        end_state(Some(1e-12)),
    );
    let scale = tighter.abs();
    assert!(
        (tight - tighter).abs() < 1e-7 * scale,
        "{tight} vs {tighter}"
    );
    assert!(
        (loose - tighter).abs() > 1e-5 * scale,
        "loose {loose} vs {tighter}"
    );
    // No tolerance given: the DefaultExperiment's 1e-6, between the two.
    assert_eq!(default, end_state(Some(1e-6)));
    assert_ne!(default, tight);
}

/// `model` defaults to 2 = full (docs/FlexibleArm.html, "Why full is the default"): without
/// joint inertia under a held 1 N m, well inside the validity range (hub speed below 7 rad/s,
/// tip deflection below 0.014 m over 2 s), the default equations integrate every step with
/// fmi2OK and keep the energy balance E(t) = integral of T theta_dot = T theta(t) (constant T);
/// the paper's equations (model = 1), which are not energy-consistent, run away within a
/// second. With `paper` as the default the first half would fail.
#[test]
fn the_default_model_is_full_and_survives_a_steady_torque_without_joint_inertia() {
    let (torque, h) = (1.0, 1e-3);
    let run = |model: Option<i32>| {
        let fmu = plant();
        if let Some(m) = model {
            assert_eq!(fmu.set_integer(vr::MODEL, m), OK);
        }
        assert_eq!(fmu.set_real(vr::J_H, 0.0), OK);
        fmu.initialize();
        // (t, theta, theta_dot, energy) after each step, up to the first that fails; the
        // worst status (a warning: the step left the validity range, and went on).
        let mut history = Vec::new();
        let mut status = OK;
        for i in 0..2000 {
            let t = i as f64 * h;
            assert_eq!(fmu.set_real(vr::TORQUE, torque), OK);
            let this = fmu.step(t, h);
            status = status.max(this);
            if this != OK && this != WARNING {
                break;
            }
            let [theta, theta_dot, energy] = fmu.reals(&[vr::THETA, vr::THETA_DOT, vr::ENERGY])[..]
            else {
                unreachable!()
            };
            history.push((t + h, theta, theta_dot, energy));
        }
        (status, history, fmu.messages())
    };
    let (status, full, messages) = run(None);
    assert_eq!(status, OK, "{messages:?}");
    assert_eq!(full.len(), 2000);
    let (t_end, _, speed_end, e_end) = *full.last().unwrap();
    assert!((t_end - 2.0).abs() < 1e-9);
    assert!(speed_end.abs() < 10.0, "{speed_end}");
    // Measured: worst |E - T theta| = 8.4e-7 J against E(2 s) = 8.31 J (1.0e-7) at the default
    // tolerance; the paper's equations have dE/dt = theta_dot^2 delta_dot' Mw delta besides.
    let worst = full
        .iter()
        .map(|&(_, theta, _, e)| (e - torque * theta).abs())
        .fold(0.0, f64::max);
    assert!(
        worst <= 1e-6 * e_end,
        "energy balance: {worst} J of {e_end} J"
    );
    // The same run with the paper's equations: fmi2Discard, or a hub speed no torque of 1 N m
    // can give a 0.24 kg m^2 arm in 2 s (8.3 rad/s rigid).
    let (status, paper, messages) = run(Some(1));
    let runaway = paper.iter().any(|&(_, _, speed, _)| speed.abs() > 100.0);
    assert!(
        status == DISCARD || runaway,
        "the paper's equations did not diverge: {status}, {:?}, {messages:?}",
        paper.last()
    );
    assert!(paper.len() < 1000, "diverged after {} steps", paper.len());
    // And the default read back (after the runs, so that with `paper` as the default the test
    // fails on the runaway above, not only on the number).
    let fmu = plant();
    fmu.initialize();
    let mut model = 0;
    assert_eq!(fmi2GetInteger(fmu.c, &vr::MODEL, 1, &mut model), OK);
    assert_eq!(model, 2, "the default model is full");
}

/// The paper's equations (model = 1, not the default) with J_h = 0, initialized, a torque of
/// 1 N m set: held, they run away at about 0.76 s.
fn paper_runaway() -> Fmu {
    let fmu = plant();
    assert_eq!(fmu.set_integer(vr::MODEL, 1), OK);
    assert_eq!(fmu.set_real(vr::J_H, 0.0), OK);
    fmu.initialize();
    assert_eq!(fmu.set_real(vr::TORQUE, 1.0), OK);
    fmu
}

/// On fmi2Discard the FMU reports where the integration stopped, inside the step, not tc:
/// the paper's equations (model = 1, not the default) with J_h = 0 under a held 1 N m diverge
/// at about 0.76 s.
#[test]
fn a_failed_step_reports_where_it_stopped_not_where_it_began() {
    let fmu = paper_runaway();
    assert_eq!(fmu.step(0.0, 2.0), DISCARD);
    let mut last = f64::NAN;
    assert_eq!(fmi2GetRealStatus(fmu.c, 2, &mut last), OK);
    assert!(last > 0.5 && last < 1.0, "stopped at {last}");
    assert_eq!(fmu.get_real(vr::TIME), last);
    assert!(fmu.reals(&STATE).iter().all(|v| v.is_finite()));
}

/// `model` changes the equations integrated: the FMU follows the core's Full equations and
/// leaves the Paper ones measurably, on a fast spin where the two differ.
#[test]
fn the_model_parameter_selects_the_equations() {
    use flexarm_fmu::arm::{ArmDynamics, ArmParams, ModelVariant};
    use flexarm_fmu::integrator::{Dopri5, Tolerance};
    let core = |variant| {
        let mut d = ArmDynamics::new(&ArmParams::paper(), variant).unwrap();
        d.torque = 10.0;
        let mut y = vec![0.0; 6];
        y[3] = 15.0;
        let mut solver = Dopri5::new(6);
        for i in 0..500 {
            let t = i as f64 * 1e-3;
            solver
                .advance(&d, &mut y, t, t + 1e-3, Tolerance::from_rtol(1e-10))
                .unwrap();
        }
        y
    };
    let (full, paper) = (core(ModelVariant::Full), core(ModelVariant::Paper));
    for (model, want, other) in [(2, &full, &paper), (1, &paper, &full)] {
        let fmu = plant();
        assert_eq!(fmu.set_integer(vr::MODEL, model), OK);
        assert_eq!(fmu.set_real(vr::THETA_DOT_START, 15.0), OK);
        assert_eq!(fmu.setup(Some(1e-10), 0.0, None), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
        run(&fmu, 0.0, 1e-3, 500, |_| 10.0);
        let got = fmu.reals(&STATE);
        let d1 = want[1].abs();
        assert!(
            (got[1] - want[1]).abs() < 1e-7 * d1,
            "model {model}: {got:?} vs {want:?}"
        );
        // 100 times the agreement above, at least: the two equations are told apart.
        assert!(
            (got[1] - other[1]).abs() > 1e-5 * d1,
            "model {model} is not the other one: {got:?} vs {other:?}"
        );
    }
}

/// A step that cannot be finished is reported at the default logging settings, with where and
/// why, and every error that follows names that cause (the importer's next call is often a
/// refused fmi2SetReal in StepFailed, which alone would say nothing about the arm).
#[test]
fn a_failed_step_is_reported_by_default_and_named_by_later_errors() {
    let fmu = paper_runaway();
    assert_eq!(fmu.step(0.0, 2.0), DISCARD);
    let report = fmu.last_message();
    assert!(
        report.starts_with(
            "fmi2DoStep: the last fmi2DoStep, from t = 0 by h = 2, stopped at t = 0.7"
        ),
        "{report}"
    );
    assert_eq!(fmu.set_real(vr::TORQUE, 0.0), ERROR);
    let refusal = fmu.last_message();
    assert!(
        refusal.contains("not allowed in state StepFailed"),
        "{refusal}"
    );
    assert!(refusal.contains("stopped at t = 0.7"), "{refusal}");
    // Still named in the Error state; fmi2Reset forgets it.
    assert_eq!(fmu.step(0.0, 1e-3), ERROR);
    assert!(fmu.last_message().contains("stopped at t = 0.7"));
    assert_eq!(fmi2Reset(fmu.c), OK);
    assert_eq!(fmu.set_real(vr::THETA, 0.0), ERROR);
    assert!(!fmu.last_message().contains("stopped at"));
}

/// The physics options reach the equations through the FMU's parameters: gravity gives the
/// textbook static deflection of a cantilever under its weight and the payload's, geometric
/// stiffening keeps a fast-spinning arm from the softening the plain equations show, the
/// initial modal state is the one set.
#[test]
fn gravity_stiffening_and_initial_deflection_reach_the_equations() {
    // Hub held (huge J_h), damped to settle: w(L) = -(q L^4 / 8EI + P L^3 / 3EI) = -16.481 mm.
    let fmu = plant();
    for (r, v) in [
        (vr::J_H, 1e12),
        (vr::G, 9.81),
        (vr::ZETA_1, 0.5),
        (vr::ZETA_2, 0.5),
    ] {
        assert_eq!(fmu.set_real(r, v), OK);
    }
    fmu.initialize();
    run(&fmu, 0.0, 1e-2, 300, |_| 0.0);
    let (q, p, l, ei) = (0.2 * 9.81 / 1.2, 0.1 * 9.81, 1.2f64, 60.0);
    let textbook = -(q * l.powi(4) / (8.0 * ei) + p * l.powi(3) / (3.0 * ei));
    let w = fmu.get_real(vr::TIP_DEFLECTION);
    assert!((w / textbook - 1.0).abs() < 1e-3, "{w} vs {textbook}");
    assert!(fmu.get_real(vr::TIP_VELOCITY).abs() < 1e-6);

    // 5 N m held for 12 s on J_h = 2 spins the hub past the first clamped frequency.
    let peak = |stiffening: i32| {
        let fmu = plant();
        assert_eq!(
            fmi2SetBoolean(fmu.c, &vr::GEOMETRIC_STIFFENING, 1, &stiffening),
            OK
        );
        fmu.initialize();
        let mut peak: f64 = 0.0;
        for i in 0..1200 {
            let t = i as f64 * 1e-2;
            assert_eq!(fmu.set_real(vr::TORQUE, 5.0), OK);
            // A soft breach is logged, and the step is fmi2OK.
            let status = fmu.step(t, 1e-2);
            assert_eq!(status, OK, "fmi2DoStep: {status} {:?}", fmu.messages());
            peak = peak.max(fmu.get_real(vr::TIP_DEFLECTION).abs());
        }
        let warnings: Vec<(String, String)> = fmu
            .breaches()
            .into_iter()
            .map(|(rule, hard, status, message)| {
                assert!(!hard && status == WARNING, "{message}");
                (rule, message)
            })
            .collect();
        let mut on = 0;
        assert_eq!(
            fmi2GetBoolean(fmu.c, &vr::GEOMETRIC_STIFFENING, 1, &mut on),
            OK
        );
        assert_eq!(on, stiffening);
        (peak, warnings)
    };
    let ((plain, warned), (stiffened, quiet)) = (peak(0), peak(1));
    // Trust: leaving the model's validity is a warning at the default logging settings, once
    // per breach entered, with the numbers; the stiffened arm never leaves it.
    assert!(quiet.is_empty(), "{quiet:?}");
    assert!(!warned.is_empty() && warned.len() <= 3, "{warned:?}");
    assert_eq!(warned[0].0, "hub_speed", "{warned:?}");
    assert!(
        warned[0]
            .1
            .contains("passes 0.8 x the first clamped frequency 26.4"),
        "{warned:?}"
    );
    assert!(plain > 0.1, "without the term the beam softens: {plain}");
    assert!(
        stiffened < 0.02,
        "with it the beam stays stiff: {stiffened}"
    );

    // The initial modal state is the one set.
    let fmu = plant();
    assert_eq!(fmu.set_real(vr::DELTA_START_2, 1e-4), OK);
    assert_eq!(fmu.set_real(vr::DELTA_DOT_START_1, -0.01), OK);
    fmu.initialize();
    assert_eq!(fmu.reals(&STATE), [0.0, 0.0, 1e-4, 0.0, -0.01, 0.0]);
}

/// zeta[j] is the damping ratio of clamped mode j: with the hub held, the eigenvalues of the
/// Model Exchange Jacobian are -zeta omega +- i omega sqrt(1 - zeta^2).
#[test]
fn modal_damping_ratios_are_the_jacobians() {
    let fmu = Fmu::instantiate_me(INTERFACE.guid).unwrap();
    for (r, v) in [(vr::J_H, 1e12), (vr::ZETA_1, 0.05), (vr::ZETA_2, 0.1)] {
        assert_eq!(fmu.set_real(r, v), OK);
    }
    fmu.start_continuous_time();
    let states = flexarm_fmu::interface::flexible_arm::STATES;
    let ders = flexarm_fmu::interface::flexible_arm::DERIVATIVES;
    let mut a = nalgebra::DMatrix::zeros(6, 6);
    for k in 0..6 {
        let col = fmu.directional(&ders, &[states[k]], &[1.0]);
        for i in 0..6 {
            a[(i, k)] = col[i];
        }
    }
    let lambda = flexarm_fmu::control::eig::eigenvalues(&a).unwrap();
    let mut ratios: Vec<(f64, f64)> = lambda
        .iter()
        .filter(|z| z.im > 1.0)
        .map(|z| (z.norm(), -z.re / z.norm()))
        .collect();
    ratios.sort_by(|p, q| p.0.total_cmp(&q.0));
    assert_eq!(ratios.len(), 2, "{lambda:?}");
    assert!((ratios[0].1 - 0.05).abs() < 1e-6, "{ratios:?}");
    assert!((ratios[1].1 - 0.1).abs() < 1e-6, "{ratios:?}");
}

/// mode_shapes = payload takes the a_j from the clamped-free frequency equation with the tip
/// mass and inertia set; the calculated parameters show the a_j in use and the model's
/// frequencies (hub held, hub free) before any step.
#[test]
fn payload_mode_shapes_and_the_calculated_frequencies() {
    let calculated = |setup: &dyn Fn(&Fmu)| {
        let fmu = plant();
        setup(&fmu);
        assert_eq!(fmu.setup(None, 0.0, None), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        fmu.reals(&[
            vr::MODE_EIGENVALUE_1,
            vr::MODE_EIGENVALUE_2,
            vr::OMEGA_CLAMPED_1,
            vr::OMEGA_CLAMPED_2,
            vr::OMEGA_FREE_1,
            vr::OMEGA_FREE_2,
        ])
    };
    // Given: the paper's a_j and its frequencies (26.435, 206.656 held; 27.9486, 206.871 free).
    let given = calculated(&|_| {});
    assert_eq!(&given[..2], &[1.42, 4.11]);
    for (got, want) in given[2..].iter().zip([26.435, 206.656, 27.9486, 206.871]) {
        assert!((got - want).abs() < 1e-3 * want, "{given:?}");
    }
    // Payload without tip inertia: the paper's 1.42 and 4.11 are these roots, rounded.
    let paper_ratio = calculated(&|f| {
        assert_eq!(f.set_integer(vr::MODE_SHAPES, 2), OK);
        assert_eq!(f.set_real(vr::J_PAYLOAD, 0.0), OK);
    });
    assert!((paper_ratio[0] - 1.42).abs() < 5e-3 && (paper_ratio[1] - 4.11).abs() < 5e-3);
    // No payload: the textbook clamped-free roots.
    let bare = calculated(&|f| {
        assert_eq!(f.set_integer(vr::MODE_SHAPES, 2), OK);
        assert_eq!(f.set_real(vr::J_PAYLOAD, 0.0), OK);
        assert_eq!(f.set_real(vr::M_PAYLOAD, 0.0), OK);
    });
    assert!((bare[0] - 1.875_104_068_7).abs() < 1e-9 && (bare[1] - 4.694_091_133).abs() < 1e-9);
    // With exact clamped-free shapes the hub-held frequencies are the beam's: a^2 sqrt(EI / m L^3).
    let scale = (60.0f64 / (0.2 * 1.2f64.powi(3))).sqrt();
    assert!(
        (bare[2] / (bare[0].powi(2) * scale) - 1.0).abs() < 1e-8,
        "{bare:?}"
    );
    // The hub-free frequencies are the Model Exchange Jacobian's (its eigenvalues +-i omega).
    let fmu = Fmu::instantiate_me(INTERFACE.guid).unwrap();
    fmu.start_continuous_time();
    let omega = fmu.reals(&[vr::OMEGA_FREE_1, vr::OMEGA_FREE_2]);
    assert!((omega[0] - given[4]).abs() < 1e-12 * omega[0]);
    assert_eq!(fmu.set_integer(vr::MODE_SHAPES, 3), ERROR);
}

/// The paper's equations create energy (dE/dt = theta_dot^2 delta_dot' Mw delta beside the
/// torque's power): with a light hub they run away, and the FMU says so at the default logging
/// settings once the created energy passes 1 % of the arm's, long before the step fails; the
/// failure names it too. With the paper's heavy hub the created energy averages out and nothing
/// is reported.
#[test]
fn the_paper_equations_energy_creation_is_reported_before_it_runs_away() {
    let run = |j_h: f64| {
        let fmu = plant();
        assert_eq!(fmu.set_integer(vr::MODEL, 1), OK);
        assert_eq!(fmu.set_real(vr::J_H, j_h), OK);
        fmu.initialize();
        let mut first_warning = None;
        let mut failed = None;
        for i in 0..2000 {
            let t = i as f64 * 1e-3;
            assert_eq!(fmu.set_real(vr::TORQUE, 1.0), OK);
            let before = fmu.soft_breaches().len();
            match fmu.step(t, 1e-3) {
                OK if fmu.soft_breaches().len() > before => {
                    first_warning.get_or_insert(t + 1e-3);
                }
                OK => {}
                _ => {
                    failed = Some(t);
                    break;
                }
            }
        }
        (first_warning, failed, fmu.messages(), fmu.breaches())
    };
    let (warned, failed, messages, breaches) = run(0.0);
    let (warned, failed) = (warned.expect("a warning"), failed.expect("the runaway"));
    assert_eq!(breaches[0].0, "created_energy", "{breaches:?}");
    eprintln!("J_h = 0: warned at {warned} s, failed at {failed} s");
    assert!(
        warned < 0.5 && warned < failed - 0.2,
        "{warned} vs {failed}"
    );
    assert!(
        messages[0].contains("have created") && messages[0].contains("model = 2 (full)"),
        "{messages:?}"
    );
    // The state explodes within one step (theta_dot past 1e11 rad/s): the integrator cannot
    // meet the tolerance, and the failure names the breaches the state was in.
    let discard = messages.last().unwrap();
    assert!(
        discard.contains("stopped at")
            && discard.contains("soft validity breaches")
            && discard.contains("created_energy"),
        "{discard}"
    );
    let (warned, failed, messages, _) = run(2.0);
    assert_eq!((warned, failed), (None, None), "{messages:?}");
}
