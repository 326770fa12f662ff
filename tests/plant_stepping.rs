//! Stepping the FlexibleArm FMU (Co-Simulation): communication steps and the stop time, the
//! experiment's tolerance, and a step that cannot be finished.

use flexarm_fmu::interface::flexible_arm::{vr, INTERFACE};
use flexarm_fmu::test_kit::fmi2::*;

/// The paper's equations (model = 1, not the default) with J_h = 0, initialized, a torque of
/// 1 N m set: held, they run away at about 0.76 s.
fn paper_runaway() -> Fmu {
    let fmu = Fmu::plant();
    assert_eq!(fmu.set_integer(vr::MODEL, 1), OK);
    assert_eq!(fmu.set_real(vr::J_H, 0.0), OK);
    fmu.initialize();
    assert_eq!(fmu.set_real(vr::TORQUE, 1.0), OK);
    fmu
}

#[test]
fn variable_communication_steps_and_exact_landing() {
    let fmu = Fmu::plant();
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
    let fmu = Fmu::plant();
    assert_eq!(fmu.setup(None, 0.0, Some(0.01)), OK);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
    assert_eq!(fmu.step(0.0, 0.01), OK);
    assert_eq!(fmu.step(0.01, 0.01), ERROR);
    assert!(fmu.last_message().contains("stopTime"));
}

/// The tolerance of fmi2SetupExperiment reaches the integrator: a loose one moves the result
/// by far more than a tight one does against a tighter still.
#[test]
fn the_experiment_tolerance_reaches_the_integrator() {
    let end_state = |tolerance: Option<f64>| {
        let fmu = Fmu::plant();
        assert_eq!(fmu.setup(tolerance, 0.0, None), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
        fmu.run_torque(0.0, 0.05, 20, |t| if t < 0.2 { 20.0 } else { 0.0 });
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
    assert!(fmu.reals(INTERFACE.states).iter().all(|v| v.is_finite()));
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
