//! The ArmController FMU called in-process: design figures, direct feedthrough, bad designs.

use flexarm_fmu::interface::arm_controller::{vr, INTERFACE};
use flexarm_fmu::interface::{flexible_arm, Causality, Start};
use flexarm_fmu::test_kit::fmi2::*;
use flexarm_fmu::test_kit::vrs::{measured_names, CONTROLLER_MEASURED};

fn controller(setup: impl Fn(&Fmu)) -> Fmu {
    let fmu = Fmu::instantiate(INTERFACE.guid).expect("the controller instantiates");
    setup(&fmu);
    fmu
}

const GAINS: [u32; 4] = [vr::K_PF_1, vr::K_PF_2, vr::K_VF_1, vr::K_VF_2];

#[test]
fn fast_gains_reproduce_the_paper_within_one_percent() {
    for (j_h, printed) in [
        (2.0, [-0.1772, -2.8513, -2.9389, -2.4436]),
        (0.0, [-0.4380, -17.6052, -2.9425, -2.0143]),
    ] {
        let fmu = controller(|f| assert_eq!(f.set_real(vr::J_H, j_h), OK));
        fmu.initialize();
        for (got, want) in fmu.reals(&GAINS).iter().zip(printed) {
            assert!(
                (got / want - 1.0).abs() < 0.01,
                "J_h = {j_h}: {got} vs {want}"
            );
        }
        let [w1, w2] = fmu.reals(&[vr::OMEGA_CLAMPED_1, vr::OMEGA_CLAMPED_2])[..] else {
            unreachable!()
        };
        assert!(
            (w1 - 26.43).abs() < 0.01 && (w2 - 206.66).abs() < 0.01,
            "{w1} {w2}"
        );
        assert!((fmu.get_real(vr::EPSILON) - (1.0f64 / 267.553_685).sqrt()).abs() < 1e-6);
    }
}

#[test]
fn calculated_parameters_are_readable_in_initialization_mode() {
    let fmu = controller(|_| {});
    assert_eq!(fmu.setup(None, 0.0, None), OK);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    assert!((fmu.get_real(vr::K_PF_2) + 2.8513).abs() < 1e-3);
    // Parameters may still change there, and the design follows.
    assert_eq!(fmu.set_real(vr::J_H, 0.0), OK);
    assert!((fmu.get_real(vr::K_PF_2) + 17.6052).abs() < 0.02);
}

/// Direct feedthrough: the torque read right after setting the inputs is the law applied to them.
#[test]
fn torque_follows_the_inputs_at_the_same_communication_point() {
    for law in [1, 2] {
        let fmu = controller(|f| assert_eq!(f.set_integer(vr::LAW, law), OK));
        fmu.initialize();
        let m11 = 2.0 + 0.001 + 0.2 * 1.44 / 3.0 + 0.1 * 1.44;
        let inputs = [
            (vr::THETA_REF, 1.0),
            (vr::THETA_REF_DOT, 0.5),
            (vr::THETA_REF_DDOT, 0.25),
            (vr::THETA, 0.2),
            (vr::THETA_DOT, 0.1),
        ];
        for (r, v) in inputs {
            assert_eq!(fmu.set_real(r, v), OK);
        }
        let computed = m11 * (0.25 + 8.0 * (0.5 - 0.1) + 16.0 * (1.0 - 0.2));
        let slow = fmu.get_real(vr::TORQUE_SLOW);
        assert!(
            (slow - computed).abs() < 1e-12 * computed,
            "{slow} vs {computed}"
        );
        // With no deflection the fast part acts on -zeta_bar alone; under computed torque it is 0.
        let fast = fmu.get_real(vr::TORQUE_FAST);
        assert_eq!(fast == 0.0, law == 1);
        assert_eq!(fmu.get_real(vr::TORQUE), slow + fast);
        // A new deflection changes the composite torque at once, not after a step.
        assert_eq!(fmu.set_real(vr::DELTA_1, -0.01), OK);
        let moved = fmu.get_real(vr::TORQUE);
        assert_eq!(moved != slow + fast, law == 2);
        assert_eq!(fmu.step(0.0, 1e-3), OK);
        assert_eq!(fmu.get_real(vr::TORQUE), moved, "the block has no state");
    }
}

#[test]
fn bad_designs_fail_at_exit_initialization_with_the_reason() {
    let cases: [(u32, f64, &str); 4] = [
        (vr::Q, 0.0, "LQR weight q = 0"),
        (vr::R, -5.0, "LQR weight r = -5"),
        (vr::K_V, 0.0, "not asymptotically stable"),
        (vr::K_P, -16.0, "not asymptotically stable"),
    ];
    for (r, v, why) in cases {
        let fmu = controller(|f| assert_eq!(f.set_real(r, v), OK));
        assert_eq!(fmu.setup(None, 0.0, None), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), ERROR);
        assert!(
            fmu.last_message().contains(why),
            "{why}: {}",
            fmu.last_message()
        );
    }
    let fmu = controller(|_| {});
    assert_eq!(fmu.set_real(vr::Q, f64::NAN), ERROR);
    assert!(fmu.last_message().contains("parameter q = NaN"));
    let fmu = controller(|_| {});
    assert_eq!(fmu.set_integer(vr::LAW, 0), ERROR);
    // The plant's parameters are range-checked when set, exactly as the plant FMU checks them.
    for (r, v, why) in [
        (
            vr::M_BEAM,
            0.0,
            "parameter m_beam = 0 must be finite and > 0",
        ),
        (vr::J_H, -1.0, "parameter J_h = -1 must be finite and >= 0"),
        (vr::A_2, 31.0, "parameter a[2] = 31 must be in (0, 30]"),
    ] {
        let fmu = controller(|_| {});
        assert_eq!(fmu.set_real(r, v), ERROR);
        assert!(fmu.last_message().contains(why), "{}", fmu.last_message());
    }
}

#[test]
fn a_non_finite_input_is_discarded() {
    let fmu = controller(|_| {});
    fmu.initialize();
    let before = fmu.get_real(vr::TORQUE);
    assert_eq!(fmu.set_real(vr::THETA, f64::NAN), DISCARD);
    assert_eq!(fmu.get_real(vr::TORQUE), before);
}

/// The measurement the closed loop sets every step, six inputs in one call, is set whole when
/// every value is finite; a NaN among them is kept at what it was and the five others are set; a
/// call of six references of which one is a parameter (or past the inputs) sets each by its own
/// rule: the inputs, and the parameter as a parameter (the design follows it).
#[test]
fn the_six_input_measurement_is_set_by_the_rules_of_one_value_each() {
    let fmu = controller(|_| {});
    fmu.initialize();
    let start = fmu.reals(&CONTROLLER_MEASURED);
    let finite = [0.25, -1.5, 1e-3, -2e-4, 0.5, -0.125];
    assert_eq!(
        fmi2SetReal(fmu.c, CONTROLLER_MEASURED.as_ptr(), 6, finite.as_ptr()),
        OK
    );
    assert_eq!(fmu.reals(&CONTROLLER_MEASURED), finite);

    let mut with_nan = [0.5, 1.0, 2e-3, 3e-4, -0.25, 0.0625];
    with_nan[3] = f64::NAN;
    assert_eq!(
        fmi2SetReal(fmu.c, CONTROLLER_MEASURED.as_ptr(), 6, with_nan.as_ptr()),
        DISCARD
    );
    let mut kept = with_nan;
    kept[3] = finite[3];
    assert_eq!(fmu.reals(&CONTROLLER_MEASURED), kept);
    assert_ne!(start, kept);

    // K_p in place of delta[2], the other five inputs as they are: the gain is set as a
    // parameter. The slow torque (2) is M11 (k_p (theta_ref - theta) - k_v theta_dot) with
    // theta_ref = pi/2 at rest: k_p from 16 to 25 scales it by the ratio of the brackets.
    let slow_before = fmu.get_real(vr::TORQUE_SLOW);
    let mut mixed = CONTROLLER_MEASURED;
    mixed[3] = vr::K_P;
    let mut values = kept;
    values[3] = 25.0;
    assert_eq!(fmi2SetReal(fmu.c, mixed.as_ptr(), 6, values.as_ptr()), OK);
    assert_eq!(fmu.get_real(vr::K_P), 25.0);
    assert_eq!(fmu.reals(&CONTROLLER_MEASURED), kept);
    let (e, theta_dot) = (std::f64::consts::FRAC_PI_2 - kept[0], kept[1]);
    let ratio = (25.0 * e - 8.0 * theta_dot) / (16.0 * e - 8.0 * theta_dot);
    let slow_after = fmu.get_real(vr::TORQUE_SLOW);
    assert!(
        (slow_after / slow_before - ratio).abs() < 1e-12,
        "{slow_before} -> {slow_after}, ratio {ratio}"
    );

    // A reference past the inputs (the torque, an output) makes the call an error that sets
    // none of the values.
    let mut past = CONTROLLER_MEASURED;
    past[5] = vr::TORQUE;
    assert_eq!(fmi2SetReal(fmu.c, past.as_ptr(), 6, finite.as_ptr()), ERROR);
    assert_eq!(fmu.reals(&CONTROLLER_MEASURED), kept);
}

/// One fmi2SetReal of several inputs: a value the controller discards is kept at what it was
/// and named, the finite ones beside it are set (before it and after it); a value out of a
/// parameter's range in the call sets none of them.
#[test]
fn a_call_with_one_non_finite_input_sets_the_others() {
    let fmu = controller(|_| {});
    fmu.initialize();
    let discard = c"logStatusDiscard";
    assert_eq!(
        fmi2SetDebugLogging(fmu.c, 1, 1, [discard.as_ptr()].as_ptr()),
        OK
    );
    let vrs = [vr::THETA, vr::THETA_DOT, vr::DELTA_1];
    let start = fmu.reals(&vrs);
    let values = [0.25, f64::NAN, -0.5];
    assert_eq!(
        fmi2SetReal(fmu.c, vrs.as_ptr(), 3, values.as_ptr()),
        DISCARD
    );
    assert!(
        fmu.last_message()
            .contains("theta_dot = NaN must be finite; kept"),
        "{}",
        fmu.last_message()
    );
    assert_eq!(fmu.reals(&vrs), [0.25, start[1], -0.5]);

    let all_finite = [0.5, 1.5, 0.125];
    assert_eq!(fmi2SetReal(fmu.c, vrs.as_ptr(), 3, all_finite.as_ptr()), OK);
    assert_eq!(fmu.reals(&vrs), all_finite);

    let fmu = controller(|_| {});
    assert_eq!(fmu.setup(None, 0.0, None), OK);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    let with_bad_parameter = [vr::THETA, vr::J_H];
    let theta = fmu.get_real(vr::THETA);
    assert_eq!(
        fmi2SetReal(fmu.c, with_bad_parameter.as_ptr(), 2, [0.75, -1.0].as_ptr()),
        ERROR
    );
    assert_eq!(fmu.get_real(vr::THETA), theta);
}

/// The controller carries the plant's parameters with the same names and defaults, and reads
/// the plant's outputs under their own names.
#[test]
fn the_interfaces_connect_by_name() {
    for v in INTERFACE
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        // Every parameter but the laws' own is the plant's, under its name, type and default.
        if ["law", "k_p", "k_v", "q", "r"].contains(&v.name) {
            continue;
        }
        let p = flexible_arm::INTERFACE
            .by_name(v.name)
            .unwrap_or_else(|| panic!("the plant has no {}", v.name));
        assert_eq!((p.start, p.ty), (v.start, v.ty), "{}", v.name);
    }
    for name in [
        "g",
        "geometric_stiffening",
        "zeta[1]",
        "zeta[2]",
        "mode_shapes",
    ] {
        assert!(
            INTERFACE.by_name(name).is_some(),
            "the controller follows {name}"
        );
    }
    for name in &measured_names(INTERFACE.modes) {
        assert_eq!(INTERFACE.by_name(name).unwrap().causality, Causality::Input);
        assert_eq!(
            flexible_arm::INTERFACE.by_name(name).unwrap().causality,
            Causality::Output
        );
    }
    assert_eq!(
        INTERFACE.by_name("torque").unwrap().causality,
        Causality::Output
    );
    assert_eq!(
        flexible_arm::INTERFACE.by_name("torque").unwrap().causality,
        Causality::Input
    );
    assert_eq!(
        INTERFACE.by_name("theta_ref").unwrap().start,
        Some(Start::Number(std::f64::consts::FRAC_PI_2))
    );
    assert_ne!(INTERFACE.guid, flexible_arm::INTERFACE.guid);
}

#[test]
fn every_variable_is_reachable() {
    let fmu = controller(|_| {});
    fmu.initialize();
    for v in INTERFACE.variables {
        let status = match v.ty.base() {
            flexarm_fmu::interface::BaseType::Real => fmi2GetReal(fmu.c, &v.vr, 1, &mut 0.0),
            flexarm_fmu::interface::BaseType::Boolean => fmi2GetBoolean(fmu.c, &v.vr, 1, &mut 0),
            _ => fmi2GetInteger(fmu.c, &v.vr, 1, &mut 0),
        };
        assert_eq!(status, OK, "{}: {:?}", v.name, fmu.messages());
    }
}

/// k_p, k_v, q and r are tunable: set while stepping, the design follows at once; a value that
/// makes the design fail is refused and the old design stays. The plant's parameters are fixed.
#[test]
fn tunable_gains_redesign_while_running() {
    let fmu = controller(|_| {});
    fmu.initialize();
    assert_eq!(fmu.step(0.0, 1e-3), OK);
    assert_eq!(fmu.set_real(vr::Q, 60.0), OK);
    let reference = controller(|f| assert_eq!(f.set_real(vr::Q, 60.0), OK));
    reference.initialize();
    assert_eq!(fmu.reals(&GAINS), reference.reals(&GAINS));
    assert_ne!(fmu.get_real(vr::K_PF_2), -2.8513);
    assert_eq!(fmu.step(1e-3, 1e-3), OK);

    let before = fmu.reals(&GAINS);
    assert_eq!(fmu.set_real(vr::K_V, 0.0), ERROR);
    assert!(
        fmu.last_message().contains("not asymptotically stable"),
        "{}",
        fmu.last_message()
    );
    assert_eq!(fmu.get_real(vr::K_V), 8.0, "the refused value is not kept");
    assert_eq!(fmu.reals(&GAINS), before);

    let fmu = controller(|_| {});
    fmu.initialize();
    assert_eq!(fmu.set_real(vr::J_H, 0.0), ERROR);
    assert!(fmu.last_message().contains("J_h is a fixed parameter"));
}
