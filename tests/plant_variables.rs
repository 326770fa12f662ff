//! The FlexibleArm FMU's variables: the description and the model cannot drift apart, the outputs
//! agree with each other, bad values are refused with the rule and change nothing.

use flexarm_fmu::interface::flexible_arm::{vr, INTERFACE};
use flexarm_fmu::interface::{BaseType, Causality, VarType, Variability};
use flexarm_fmu::test_kit::fmi2::*;
use flexarm_fmu::test_kit::vrs::vr_of;

/// One source of truth: every variable of the modelDescription reaches the model through the
/// generated table, and the GUID is the hash of the XML text.
#[test]
fn the_interface_and_the_model_cannot_drift_apart() {
    let fmu = Fmu::plant();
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
fn tip_outputs_are_consistent() {
    let fmu = Fmu::plant();
    fmu.initialize();
    fmu.run_torque(0.0, 1e-3, 500, |t| if t < 0.2 { 10.0 } else { -10.0 });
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
    let fmu = Fmu::plant();
    fmu.initialize();
    fmu.run_torque(0.0, 1e-3, 100, |_| 1.0);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(fmu.set_real(vr::TORQUE, bad), DISCARD);
        assert_eq!(fmu.get_real(vr::TORQUE), 1.0);
    }
    // Still usable: the next step is the one the old torque gives.
    let reference = Fmu::plant();
    reference.initialize();
    reference.run_torque(0.0, 1e-3, 101, |_| 1.0);
    assert_eq!(fmu.step(0.1, 1e-3), OK);
    assert_eq!(
        fmu.reals(INTERFACE.states),
        reference.reals(INTERFACE.states)
    );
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
        let fmu = Fmu::plant();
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
    let fmu = Fmu::plant();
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
    let fmu = Fmu::plant();
    assert_eq!(fmu.set_integer(vr::MODEL, 3), ERROR);
    assert!(fmu
        .last_message()
        .contains("model = 3 is not one of its values (1 = paper, 2 = full)"));
    let fmu = Fmu::plant();
    assert_eq!(fmu.set_integer(vr::MODEL, 2), OK);
    fmu.initialize();
    fmu.run_torque(0.0, 1e-3, 200, |_| 5.0);
    let e = fmu.get_real(vr::ENERGY);
    fmu.run_torque(0.2, 1e-3, 300, |_| 0.0);
    assert!(
        (fmu.get_real(vr::ENERGY) - e).abs() < 1e-6 * e,
        "the full model conserves energy"
    );
}

/// Regression: [J_h = 5, m_beam = -1] in one call sets neither (not J_h before refusing m_beam).
#[test]
fn a_call_with_one_bad_value_sets_none() {
    let fmu = Fmu::plant();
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
    let fmu = Fmu::plant();
    assert_eq!(fmu.set_real(vr::TORQUE, 0.5), OK);
    fmu.initialize();
    assert_eq!(fmu.get_real(vr::TORQUE), 0.5);
}

/// One fmi2GetReal of states, the time, outputs and a derivative in any order gives what the
/// same references give read one at a time and in the reverse order (the states and time before
/// the first other reference take a path of their own); an unknown reference after them is an
/// error with the values before it written.
#[test]
fn a_read_of_states_and_other_variables_in_any_order_gives_each_ones_value() {
    let fmu = Fmu::plant();
    fmu.initialize();
    fmu.run_torque(0.0, 1e-3, 200, |t| if t < 0.1 { 5.0 } else { -5.0 });
    let time = vr::TIME;
    let der_theta = vr_of(&INTERFACE, "der(theta)");
    let refs = [
        vr::THETA,
        time,
        vr::DELTA_1,
        vr::TIP_DEFLECTION,
        vr::DELTA_2,
        der_theta,
        vr::THETA_DOT,
        vr::TORQUE,
    ];
    let together = fmu.reals(&refs);
    let one_by_one: Vec<f64> = refs.iter().map(|&r| fmu.reals(&[r])[0]).collect();
    let mut reversed = refs;
    reversed.reverse();
    let mut backwards = fmu.reals(&reversed);
    backwards.reverse();
    assert_eq!(together, one_by_one);
    assert_eq!(together, backwards);
    assert!((together[1] - 0.2).abs() < 1e-12, "time {}", together[1]);
    assert_eq!(together[5], together[6], "der(theta) is theta_dot");
    assert_eq!(together[7], -5.0);

    let mut out = [f64::NAN; 3];
    let with_unknown = [vr::THETA, vr::DELTA_1, 9999];
    assert_eq!(
        fmi2GetReal(fmu.c, with_unknown.as_ptr(), 3, out.as_mut_ptr()),
        ERROR
    );
    assert_eq!(out[..2], [together[0], together[2]]);
    assert!(fmu.last_message().contains("unknown value reference 9999"));
}
