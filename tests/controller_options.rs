//! The controller FMU following the plant options (gravity, damping, stiffening, mode shapes),
//! through the exported C functions, in closed loop with the plant FMU: the gravity-compensated
//! law holds the arm where the reference says, the options reach the design, a state where the
//! stiffened law has no quasi-steady deflection is an error that names the rule, and the torque's
//! directional derivatives, which depend on the state under the options, match central differences.

use flexarm_fmu::arm::frequency::exact_clamped_frequencies;
use flexarm_fmu::arm::ArmParams;
use flexarm_fmu::interface::{arm_controller, flexible_arm};
use flexarm_fmu::test_kit::fmi2::*;
use flexarm_fmu::test_kit::vrs::{CONTROLLER_MEASURED, PLANT_MEASURED};
use std::f64::consts::FRAC_PI_2;

use arm_controller::vr as c;
use flexible_arm::vr as p;

fn set_bool(fmu: &Fmu, vr: u32, value: bool) {
    assert_eq!(fmi2SetBoolean(fmu.c, &vr, 1, &(value as i32)), OK);
}

/// Plant and composite controller at 1 ms for `seconds`, the reference `theta_ref` held, gravity
/// `g_plant` in the plant and `g_controller` in the controller; the hub angle at the end.
fn hold(model: i32, theta_ref: f64, g_plant: f64, g_controller: f64, seconds: f64) -> f64 {
    let plant = Fmu::instantiate(flexible_arm::INTERFACE.guid).unwrap();
    let controller = Fmu::instantiate(arm_controller::INTERFACE.guid).unwrap();
    assert_eq!(plant.set_integer(p::MODEL, model), OK);
    assert_eq!(controller.set_integer(c::MODEL, model), OK);
    assert_eq!(plant.set_real(p::G, g_plant), OK);
    assert_eq!(plant.set_real(p::THETA_START, theta_ref), OK);
    assert_eq!(controller.set_real(c::G, g_controller), OK);
    plant.initialize();
    controller.initialize();
    assert_eq!(controller.set_real(c::THETA_REF, theta_ref), OK);
    let h = 1e-3;
    for k in 0..(seconds / h).round() as usize {
        for (from, to) in PLANT_MEASURED.into_iter().zip(CONTROLLER_MEASURED) {
            assert_eq!(controller.set_real(to, plant.get_real(from)), OK);
        }
        assert_eq!(
            plant.set_real(p::TORQUE, controller.get_real(c::TORQUE)),
            OK
        );
        assert_eq!(plant.step(k as f64 * h, h), OK, "{:?}", plant.messages());
        assert_eq!(controller.step(k as f64 * h, h), OK);
    }
    plant.get_real(p::THETA)
}

/// In a vertical plane the compensated law holds the arm at the reference, on the paper's
/// equations and on the full ones alike, the controller designing on the plant's `model`. A
/// controller on the paper's diagonal K under the full plant misses by the offset that K's
/// coupling leaves (3.392e-4 rad above 0.5 rad, derived in src/control/composite/tests/options.rs).
/// Without compensation the weight pulls the arm 0.138 rad down.
#[test]
fn the_compensated_law_holds_the_arm_against_gravity() {
    let theta_ref = 0.5;
    let paper = hold(1, theta_ref, 9.81, 9.81, 10.0);
    let full = hold(2, theta_ref, 9.81, 9.81, 10.0);
    let uncompensated = hold(1, theta_ref, 9.81, 0.0, 10.0);
    eprintln!(
        "errors: paper {:e}, full {:e}, uncompensated {:e}",
        paper - theta_ref,
        full - theta_ref,
        uncompensated - theta_ref
    );
    assert!((paper - theta_ref).abs() < 1e-8, "{paper}");
    assert!((full - theta_ref).abs() < 1e-8, "{full}");
    assert!(
        (uncompensated - theta_ref + 0.13845).abs() < 1e-4,
        "{uncompensated}"
    );
    // Horizontal, as in the paper: nothing to compensate, the paper's law.
    assert!((hold(1, FRAC_PI_2, 0.0, 0.0, 5.0) - FRAC_PI_2).abs() < 1e-5);
}

/// The options reach the design: damping changes the fast gains, payload mode shapes the
/// plant frequencies the controller reports (the same as the plant's), stiffening none of the
/// design at rest.
#[test]
fn the_options_reach_the_design() {
    let design = |setup: &dyn Fn(&Fmu)| -> Vec<f64> {
        let fmu = Fmu::instantiate(arm_controller::INTERFACE.guid).unwrap();
        setup(&fmu);
        fmu.initialize();
        fmu.reals(&[
            c::K_PF_1,
            c::K_PF_2,
            c::K_VF_1,
            c::K_VF_2,
            c::OMEGA_CLAMPED_1,
            c::OMEGA_CLAMPED_2,
        ])
    };
    let plain = design(&|_| {});
    let damped = design(&|f| {
        assert_eq!(f.set_real(c::ZETA_1, 0.05), OK);
        assert_eq!(f.set_real(c::ZETA_2, 0.05), OK);
    });
    assert_ne!(plain[..4], damped[..4]);
    assert_eq!(plain[4..], damped[4..]);
    let stiffened = design(&|f| set_bool(f, c::GEOMETRIC_STIFFENING, true));
    assert_eq!(plain, stiffened);

    // Payload mode shapes are matched to this tip mass and inertia, so the full model's first
    // clamped frequency is the exact frequency equation's (src/arm/frequency.rs: roots of a
    // determinant, no quadrature and no matrices) to 2e-6 and 1.6e-4, with J_payload = 5e-4 and 5e-3:
    // a design that dropped J_payload from the shapes would miss it by 2.5e-3 and more.
    for j_payload in [5e-4, 5e-3] {
        let payload = design(&|f| {
            assert_eq!(f.set_integer(c::MODE_SHAPES, 2), OK);
            assert_eq!(f.set_real(c::J_PAYLOAD, j_payload), OK);
        });
        let arm = ArmParams {
            j_payload,
            ..ArmParams::paper()
        };
        let exact = exact_clamped_frequencies(&arm, 2);
        let without = exact_clamped_frequencies(
            &ArmParams {
                j_payload: 0.0,
                ..arm.clone()
            },
            2,
        );
        for j in 0..2 {
            let err = (payload[4 + j] - exact[j]).abs() / exact[j];
            let dropped = (without[j] - exact[j]).abs() / exact[j];
            eprintln!(
                "J_payload {j_payload}: omega_clamped[{}] {} exact {} rel. error {err:.2e}, without J_payload {dropped:.2e}",
                j + 1,
                payload[4 + j],
                exact[j]
            );
            // The second is the Ritz bound of two shapes, not converged (5e-2 at J_payload 5e-3).
            if j == 0 {
                assert!(err < 5e-4 && dropped > 1e-3, "{err:e} {dropped:e}");
            }
        }
        assert_ne!(payload[4..], plain[4..]);
    }
}

/// With stiffening and gravity, a beam too soft to stand upright under its payload has no
/// quasi-steady deflection there: reading the torque is fmi2Discard naming the rule (the
/// measured state, not the parameters, is to blame), and the instance goes on once the arm
/// hangs down.
#[test]
fn no_quasi_steady_deflection_is_an_error_that_names_the_rule() {
    let fmu = Fmu::instantiate(arm_controller::INTERFACE.guid).unwrap();
    set_bool(&fmu, c::GEOMETRIC_STIFFENING, true);
    assert_eq!(fmu.set_real(c::G, 9.81), OK);
    assert_eq!(fmu.set_real(c::EI, 0.5), OK);
    // Hanging down, the target the beam can hold (upright it buckles: see design_model.rs).
    assert_eq!(fmu.set_real(c::THETA_REF, -FRAC_PI_2), OK);
    fmu.initialize();
    assert_eq!(fmu.set_real(c::THETA_REF, FRAC_PI_2), OK);
    assert_eq!(fmu.set_real(c::THETA, FRAC_PI_2), OK);
    let mut torque = 0.0;
    assert_eq!(fmi2GetReal(fmu.c, &c::TORQUE, 1, &mut torque), DISCARD);
    let message = fmu.last_message();
    assert!(
        message.contains("torque is not available") && message.contains("not positive definite"),
        "{message}"
    );
    assert_eq!(fmu.set_real(c::THETA, -FRAC_PI_2), OK);
    assert!(fmu.get_real(c::TORQUE).is_finite());
    assert_eq!(fmu.step(0.0, 1e-3), OK);
}

/// With gravity and stiffening the torque depends on theta (cos, sin) and theta_dot (the
/// rotating stiffness): its exact directional derivatives against central differences.
#[test]
fn the_torque_derivatives_with_options_match_central_differences() {
    let inputs = arm_controller::INPUTS;
    let mut rng = Rng(3);
    for fmu_type in [0, 1] {
        let fmu = Fmu::instantiate_with("ctl", fmu_type, arm_controller::INTERFACE.guid).unwrap();
        set_bool(&fmu, c::GEOMETRIC_STIFFENING, true);
        assert_eq!(fmu.set_real(c::G, 9.81), OK);
        assert_eq!(fmu.set_real(c::ZETA_1, 0.02), OK);
        if fmu_type == 0 {
            fmu.start_continuous_time();
        } else {
            fmu.initialize();
        }
        for _ in 0..5 {
            let scale = [1.0, 1.0, 1.0, 2.0, 10.0, 1e-3, 1e-3, 1e-2, 1e-2];
            let u: Vec<f64> = scale.iter().map(|s| rng.sym(*s)).collect();
            let torque_at = |u: &[f64]| {
                assert_eq!(fmi2SetReal(fmu.c, inputs.as_ptr(), u.len(), u.as_ptr()), OK);
                fmu.get_real(c::TORQUE)
            };
            for (k, &known) in inputs.iter().enumerate() {
                let step = 1e-6 * scale[k];
                let (mut up, mut down) = (u.clone(), u.clone());
                up[k] += step;
                down[k] -= step;
                let fd = (torque_at(&up) - torque_at(&down)) / (2.0 * step);
                torque_at(&u);
                let exact = fmu.directional(&[c::TORQUE], &[known], &[1.0])[0];
                let size = exact.abs().max(1e-3 / scale[k]);
                assert!(
                    (exact - fd).abs() <= 1e-6 * size,
                    "type {fmu_type}, input {k}: {exact} vs {fd}"
                );
            }
        }
    }
}

/// Under computed torque the law has no quasi-steady deflection to miss: where the stiffened
/// composite law has none, the computed torque and its directional derivative still exist.
#[test]
fn computed_torque_needs_no_quasi_steady_deflection() {
    let fmu = Fmu::instantiate_me(arm_controller::INTERFACE.guid).unwrap();
    set_bool(&fmu, c::GEOMETRIC_STIFFENING, true);
    assert_eq!(fmu.set_real(c::G, 9.81), OK);
    assert_eq!(fmu.set_real(c::EI, 0.5), OK);
    assert_eq!(fmu.set_integer(c::LAW, 1), OK);
    assert_eq!(fmu.set_real(c::THETA_REF, -FRAC_PI_2), OK);
    fmu.start_continuous_time();
    assert_eq!(fmu.set_real(c::THETA, FRAC_PI_2), OK);
    let torque = fmu.get_real(c::TORQUE);
    let along = fmu.directional(&[c::TORQUE], &[c::THETA_REF], &[1.0])[0];
    assert!(torque.is_finite() && along > 0.0, "{torque} {along}");
}
