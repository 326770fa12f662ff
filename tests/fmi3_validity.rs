//! Graded validity in the FMI 3.0 layer: the FMI 2.0 layer's named rules through the same shared
//! code, with the FMI 3.0 standard's statuses. The same engines' scenario as `tests/validity.rs`
//! (the paper's arm alone under 8 N m) gives the same breaches at the same times as the FMI 2.0
//! FMU: hub_speed entered at 5.921 s, small_deflection at 7.369 s (soft: logged, fmi3OK), and the
//! step to 7.692 s refused at tip_deflection_limit (hard: fmi3Discard, the FMU stays at 7.691 s,
//! terminateSimulation set, earlyReturn not). Model Exchange: soft breaches at
//! fmi3CompletedIntegratorStep, a hard one refused by fmi3GetContinuousStateDerivatives and
//! terminateSimulation. With logging off the FMU says nothing (FMI 3.0 forbids logMessage then)
//! and the statuses are the same.

use flexarm_fmu::fmi3::interface::FLEXIBLE_ARM_FMI3;
use flexarm_fmu::test_kit::fmi3::*;
use std::ptr::{null, null_mut};

/// Each soft rule the FMU reported entering, in order.
fn soft_breaches(fmu: &Fmu3) -> Vec<String> {
    fmu.messages()
        .iter()
        .filter_map(|m| m.split("entered the soft validity breach ").nth(1))
        .map(|rest| rest.split(' ').next().unwrap().to_string())
        .collect()
}

/// (status, category, message) of every soft breach logged.
fn soft_entries(fmu: &Fmu3) -> Vec<(i32, String, String)> {
    fmu.log
        .entries()
        .into_iter()
        .filter(|e| e.2.contains("entered the soft validity breach"))
        .collect()
}

/// fmi3DoStep with its outputs: (status, terminateSimulation, earlyReturn, lastSuccessfulTime).
fn do_step(fmu: &Fmu3, tc: f64, h: f64) -> (i32, u8, u8, f64) {
    let (mut event, mut terminate, mut early) = (7u8, 7u8, 7u8);
    let mut last = f64::NAN;
    let s = x::fmi3DoStep(
        fmu.c,
        tc,
        h,
        0,
        &mut event,
        &mut terminate,
        &mut early,
        &mut last,
    );
    assert_eq!(event, 0, "no events");
    (s, terminate, early, last)
}

/// The plant alone under a held torque, 1 ms steps from `start` up to `stop` or the first step
/// that is not fmi3OK: (the time it ended at, that status).
fn held_torque(fmu: &Fmu3, torque: f64, start: f64, stop: f64) -> (f64, i32) {
    let h = 1e-3;
    let mut k = 0;
    while start + (k as f64) * h < stop - 1e-9 {
        let t = start + k as f64 * h;
        assert_eq!(fmu.set("torque", &[torque]), OK);
        let (status, ..) = do_step(fmu, t, h);
        if status != OK {
            return (t, status);
        }
        k += 1;
    }
    (start + k as f64 * h, OK)
}

#[test]
fn each_breach_is_reported_when_entered_and_a_hard_limit_refuses_the_step() {
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    fmu.initialize();
    assert_eq!(fmu.get("tip_deflection_limit"), [0.5]);
    let (end, status) = held_torque(&fmu, 8.0, 0.0, 7.0);
    assert_eq!(
        (status, soft_breaches(&fmu)),
        (OK, vec!["hub_speed".into()])
    );
    assert!((end - 7.0).abs() < 1e-9);
    let entries = soft_entries(&fmu);
    assert_eq!(
        (entries[0].0, entries[0].1.as_str()),
        (WARNING, "logStatusWarning")
    );
    assert!(
        entries[0].2.starts_with("fmi3DoStep: at t = 5.921,"),
        "{entries:?}"
    );

    let mut saved = null_mut();
    assert_eq!(x::fmi3GetFMUState(fmu.c, &mut saved), OK);
    let theta_saved = fmu.get("theta");

    let (failed_at, status) = held_torque(&fmu, 8.0, end, 8.0);
    assert_eq!(status, DISCARD);
    assert!((failed_at - 7.691).abs() < 1e-9, "{failed_at}");
    assert_eq!(soft_breaches(&fmu), ["hub_speed", "small_deflection"]);
    let refusal = fmu.last();
    assert!(
        refusal.starts_with("fmi3DoStep: the step from t = 7.691"),
        "{refusal}"
    );
    assert!(
        refusal.contains("hard validity limit tip_deflection_limit")
            && refusal.contains("exceeds tip_deflection_limit x L = 0.6000 m"),
        "{refusal}"
    );
    // Refused, not taken (4.2.1: fmi3Discard leaves the FMU as it was before the call): at the
    // start of the step, inside the limit; terminateSimulation asks the importer to stop, and
    // earlyReturn is not used for a step that failed.
    let theta_before = fmu.get("theta");
    assert!(fmu.get("tip_deflection")[0].abs() <= 0.6);
    let (status, terminate, early, last) = do_step(&fmu, failed_at, 1e-3);
    assert_eq!((status, terminate, early), (DISCARD, 1, 0));
    assert!((last - failed_at).abs() < 1e-12, "{last}");
    assert_eq!(fmu.get("theta"), theta_before);
    // The computation may continue (2.2.3, fmi3Discard): a step that stays inside is taken.
    let (status, terminate, _, last) = do_step(&fmu, failed_at, 1e-5);
    assert_eq!((status, terminate), (OK, 0), "{:?}", fmu.last());
    assert!((last - failed_at - 1e-5).abs() < 1e-12);

    // Usable: back to the saved state, the same motion again, the same breaches again.
    assert_eq!(x::fmi3SetFMUState(fmu.c, saved), OK);
    assert_eq!(fmu.get("theta"), theta_saved);
    let before = soft_breaches(&fmu).len();
    let (again, status) = held_torque(&fmu, 8.0, end, 8.0);
    assert_eq!((status, again), (DISCARD, failed_at));
    assert_eq!(soft_breaches(&fmu)[before..], ["small_deflection"]);
    assert_eq!(x::fmi3FreeFMUState(fmu.c, &mut saved), OK);
    assert_eq!(x::fmi3Reset(fmu.c), OK);
    fmu.initialize();
    assert_eq!(held_torque(&fmu, 8.0, 0.0, 0.01), (0.01, OK));
}

/// The breaches the state is in travel with a serialized FMU state: a state saved inside
/// hub_speed and read back does not report it again, and reports small_deflection when entered.
#[test]
fn a_serialized_state_keeps_its_breaches() {
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    fmu.initialize();
    assert_eq!(held_torque(&fmu, 8.0, 0.0, 7.0), (7.0, OK));
    let mut saved = null_mut();
    assert_eq!(x::fmi3GetFMUState(fmu.c, &mut saved), OK);
    let mut size = 0;
    assert_eq!(x::fmi3SerializedFMUStateSize(fmu.c, saved, &mut size), OK);
    let mut bytes = vec![0u8; size];
    assert_eq!(
        x::fmi3SerializeFMUState(fmu.c, saved, bytes.as_mut_ptr(), size),
        OK
    );
    let other = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    let mut state = null_mut();
    assert_eq!(
        x::fmi3DeserializeFMUState(other.c, bytes.as_ptr(), size, &mut state),
        OK,
        "{:?}",
        other.messages()
    );
    assert_eq!(x::fmi3SetFMUState(other.c, state), OK);
    assert_eq!(held_torque(&other, 8.0, 7.0, 8.0), (7.691, DISCARD));
    assert_eq!(soft_breaches(&other), ["small_deflection"]);
}

/// Under 1e6 N m the first 1 ms step bends the tip past 0.1 L and spins the hub past 0.8
/// omega_clamped[1] (both reported); the step from 0.001 s would pass 0.5 L and is refused.
#[test]
fn a_huge_torque_is_refused_at_the_hard_limit() {
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    fmu.initialize();
    let (at, status) = held_torque(&fmu, 1e6, 0.0, 1.0);
    assert_eq!((at, status), (1e-3, DISCARD), "{:?}", fmu.messages());
    assert_eq!(soft_breaches(&fmu), ["small_deflection", "hub_speed"]);
    assert!(fmu
        .last()
        .contains("hard validity limit tip_deflection_limit"));
}

/// With logging off the FMU must not call logMessage (FMI 3.0 2.3); the statuses are the same.
#[test]
fn with_logging_off_nothing_is_logged_and_the_statuses_are_the_same() {
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    assert_eq!(x::fmi3SetDebugLogging(fmu.c, 0, 0, null()), OK);
    fmu.initialize();
    assert_eq!(held_torque(&fmu, 8.0, 0.0, 8.0), (7.691, DISCARD));
    assert!(fmu.log.entries().is_empty());
}

/// Model Exchange: the same rules at fmi3CompletedIntegratorStep (soft: logged, fmi3OK, reported
/// again after leaving; hard: terminateSimulation), and fmi3GetContinuousStateDerivatives refuses
/// a state past a hard limit with fmi3Discard (logged once however often it is asked), and
/// answers again once the state is back inside.
#[test]
fn model_exchange_reports_soft_breaches_and_refuses_hard_ones() {
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::ME);
    fmu.initialize();
    assert_eq!(x::fmi3EnterContinuousTimeMode(fmu.c), OK);
    let omega_1 = fmu.get("omega_clamped")[0];
    let completed = |fmu: &Fmu3| {
        let (mut event, mut terminate) = (7u8, 7u8);
        let s = x::fmi3CompletedIntegratorStep(fmu.c, 1, &mut event, &mut terminate);
        (s, event, terminate)
    };
    let mut dx = [0.0; 6];
    let derivatives = |fmu: &Fmu3, dx: &mut [f64; 6]| {
        x::fmi3GetContinuousStateDerivatives(fmu.c, dx.as_mut_ptr(), 6)
    };
    let spinning = [0.0, 0.0, 0.0, 0.9 * omega_1, 0.0, 0.0];
    let rest = [0.0; 6];
    // delta_1 = 0.2 bends the tip by 0.2 phi_1(1): between 0.1 L and 0.5 L with both soft rules.
    let bent = [0.0, 0.2, 0.0, 0.9 * omega_1, 0.0, 0.0];
    let broken = [0.0, 0.5, 0.0, 0.0, 0.0, 0.0];
    let mut t = 0.0;
    let mut go = |x_: &[f64; 6]| {
        t += 1e-3;
        assert_eq!(x::fmi3SetTime(fmu.c, t), OK);
        assert_eq!(x::fmi3SetContinuousStates(fmu.c, x_.as_ptr(), 6), OK);
    };
    for x_ in [spinning, spinning, rest, spinning, bent] {
        go(&x_);
        assert_eq!(derivatives(&fmu, &mut dx), OK);
        assert_eq!(completed(&fmu), (OK, 0, 0));
    }
    assert_eq!(
        soft_breaches(&fmu),
        ["hub_speed", "hub_speed", "small_deflection"]
    );
    assert!(soft_entries(&fmu).iter().all(|e| e.0 == WARNING));
    go(&broken);
    let logged = fmu.messages().len();
    for _ in 0..3 {
        assert_eq!(derivatives(&fmu, &mut dx), DISCARD);
    }
    let refusals = &fmu.messages()[logged..];
    assert_eq!(refusals.len(), 1, "{refusals:?}");
    assert!(
        refusals[0].starts_with("fmi3GetContinuousStateDerivatives")
            && refusals[0].contains("tip_deflection_limit"),
        "{refusals:?}"
    );
    assert_eq!(completed(&fmu), (OK, 0, 1));
    assert!(fmu.last().contains("terminateSimulation"));
    // A solver that goes back to a state inside goes on.
    go(&rest);
    assert_eq!(derivatives(&fmu, &mut dx), OK);
    assert_eq!(completed(&fmu), (OK, 0, 0));
}
