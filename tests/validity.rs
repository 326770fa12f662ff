//! Graded validity. The default configuration (model = full) never diverges inside its validity
//! range: over random arms, options and torque histories, every soft breach the FMU reports is
//! the one its rule gives from the outputs (|w(L)| > 0.1 L: small_deflection; without stiffening
//! |theta_dot| > 0.8 omega_clamped[1]: hub_speed), at the step it is entered, each time; a step
//! fails only after a breach or for a named hard limit, and without a breach every step is fmi2OK
//! and the energy balance holds. The paper's equations (model = 1), which the same sweep drives
//! to failures, are reported first too. Then the hard limits: tip_deflection_limit and the
//! refused step in Co-Simulation, fmi2GetDerivatives and fmi2CompletedIntegratorStep in Model
//! Exchange, and the instance left usable.

use flexarm_fmu::interface::flexible_arm::{vr, INTERFACE};
use flexarm_fmu::test_kit::fmi2::*;

struct Outcome {
    first_warning: Option<f64>,
    failure: Option<(f64, String)>,
    /// Worst |E(t) - E(0) - work of the torque - work of gravity| over the run, and the largest E.
    energy_error: f64,
    energy_scale: f64,
    /// How often each rule was entered, as the outputs say and as the FMU reported:
    /// (small_deflection, hub_speed).
    entered: [usize; 2],
}

/// The soft breaches reported since `seen` of them, and the new count.
fn new_breaches(fmu: &Fmu, seen: usize) -> (Vec<String>, usize) {
    let all = fmu.soft_breaches();
    let n = all.len();
    (all.into_iter().skip(seen).collect(), n)
}

fn run(rng: &mut Rng, model: Option<i32>) -> (Outcome, String) {
    let fmu = Fmu::instantiate(INTERFACE.guid).unwrap();
    let mut draw = |lo: f64, hi: f64| lo + (hi - lo) * rng.next();
    let l = draw(0.6, 2.0);
    let params = [
        // Light hubs often: there the paper's equations run away.
        (vr::J_H, 5.0 * draw(0.0, 1.0).powi(3)),
        (vr::M_BEAM, draw(0.1, 1.0)),
        (vr::M_PAYLOAD, draw(0.0, 0.5)),
        (vr::J_PAYLOAD, draw(0.0, 0.005)),
        (vr::L, l),
        (vr::EI, draw(20.0, 200.0)),
        (vr::ZETA_1, draw(0.0, 0.05)),
        (vr::ZETA_2, draw(0.0, 0.05)),
    ];
    let stiffening = draw(0.0, 1.0) < 0.5;
    let torque_amplitude = draw(0.2, 20.0);
    let frequency = draw(0.2, 20.0);
    let bias = draw(0.0, 5.0);
    let mut config = format!(
        "stiffening {stiffening}, torque {bias:.2} + {torque_amplitude:.2} sin {frequency:.2} t"
    );
    for (r, v) in params {
        assert_eq!(fmu.set_real(r, v), OK);
        config.push_str(&format!(", vr {r} = {v:.4}"));
    }
    if let Some(m) = model {
        assert_eq!(fmu.set_integer(vr::MODEL, m), OK);
    }
    assert_eq!(
        fmi2SetBoolean(fmu.c, &vr::GEOMETRIC_STIFFENING, 1, &(stiffening as i32)),
        OK
    );
    fmu.initialize();
    let omega_1 = fmu.get_real(vr::OMEGA_CLAMPED_1);
    let h = 1e-3;
    let mut outcome = Outcome {
        first_warning: None,
        failure: None,
        energy_error: 0.0,
        energy_scale: 0.0,
        entered: [0, 0],
    };
    let e0 = fmu.get_real(vr::ENERGY);
    let (mut work, mut theta) = (0.0, fmu.get_real(vr::THETA));
    let (mut seen, mut inside) = (0, [false, false]);
    for k in 0..2000 {
        let t = k as f64 * h;
        // Held over the step, as a master does: the work is T (theta(t + h) - theta(t)).
        let torque = bias + torque_amplitude * (frequency * t).sin();
        assert_eq!(fmu.set_real(vr::TORQUE, torque), OK);
        let status = fmu.step(t, h);
        let (reported, count) = new_breaches(&fmu, seen);
        seen = count;
        if status != OK {
            assert!(
                reported.is_empty(),
                "{reported:?} at a failed step: {config}"
            );
            outcome.failure = Some((t, fmu.last_message()));
            break;
        }
        if !reported.is_empty() {
            outcome.first_warning.get_or_insert(t + h);
        }
        // The rules from the outputs: each entered now is reported now, and nothing else of
        // theirs is.
        let [w, speed] = fmu.reals(&[vr::TIP_DEFLECTION, vr::THETA_DOT])[..] else {
            unreachable!()
        };
        let now = [
            w.abs() > 0.1 * l,
            !stiffening && speed.abs() > 0.8 * omega_1,
        ];
        for (i, name) in ["small_deflection", "hub_speed"].iter().enumerate() {
            let expected = now[i] && !inside[i];
            let got = reported.iter().filter(|r| r == name).count();
            assert_eq!(
                got,
                expected as usize,
                "{name} at t = {} (w = {w}, theta_dot = {speed}, omega_1 = {omega_1}): {config}",
                t + h
            );
            outcome.entered[i] += got;
        }
        inside = now;
        if model != Some(1) {
            assert!(
                !reported.iter().any(|r| r == "created_energy"),
                "the full model creates no energy: {config}"
            );
        }
        let now = fmu.get_real(vr::THETA);
        work += torque * (now - theta);
        theta = now;
        // Damping only takes energy out: the balance is an inequality then, checked as such.
        let e = fmu.get_real(vr::ENERGY);
        let excess = e - e0 - work;
        outcome.energy_error = outcome.energy_error.max(excess);
        outcome.energy_scale = outcome.energy_scale.max(e.abs()).max(work.abs());
    }
    (outcome, config)
}

/// A failed step names a hard limit or follows a breach reported before it.
fn check_failure(o: &Outcome, config: &str) {
    if let Some((f, message)) = &o.failure {
        let named = message.contains("hard validity limit");
        match o.first_warning {
            Some(w) => assert!(w <= *f, "failed at {f} before the warning at {w}: {config}"),
            None => assert!(
                named,
                "failed at {f} without a breach: {message} ({config})"
            ),
        }
    }
}

#[test]
fn the_default_model_fails_only_after_warning_and_keeps_its_energy_balance() {
    let mut rng = Rng(2026);
    let (mut quiet, mut warned, mut entered) = (0, 0, [0, 0]);
    for _ in 0..40 {
        let (o, config) = run(&mut rng, None);
        entered[0] += o.entered[0];
        entered[1] += o.entered[1];
        check_failure(&o, &config);
        match o.first_warning {
            None => {
                quiet += 1;
                assert!(o.failure.is_none(), "failed without warning: {config}");
                assert!(
                    o.energy_error <= 1e-5 * o.energy_scale.max(1e-6),
                    "energy created: {} of {} ({config})",
                    o.energy_error,
                    o.energy_scale
                );
            }
            Some(_) => warned += 1,
        }
    }
    eprintln!(
        "default model: {quiet} runs inside the range, {warned} warned; small_deflection entered {} times, hub_speed {}",
        entered[0], entered[1]
    );
    assert!(
        quiet >= 10 && warned >= 3,
        "{quiet} / {warned}: the sweep must cover both"
    );
    assert!(
        entered[0] >= 3 && entered[1] >= 3,
        "{entered:?}: the sweep must enter both rules"
    );
}

#[test]
fn the_paper_equations_fail_only_after_warning() {
    let mut rng = Rng(2026);
    let mut failures = 0;
    for _ in 0..40 {
        let (o, config) = run(&mut rng, Some(1));
        check_failure(&o, &config);
        if o.failure.is_some() {
            failures += 1;
        }
    }
    eprintln!(
        "paper model: {failures} of 40 runs failed, each after a warning or at a named limit"
    );
    assert!(failures >= 1);
}

/// fmi2GetRealStatus(fmi2LastSuccessfulTime).
fn last_successful_time(fmu: &Fmu) -> f64 {
    let mut t = f64::NAN;
    assert_eq!(fmi2GetRealStatus(fmu.c, 2, &mut t), OK);
    t
}

/// The plant alone under a held torque, 1 ms steps from `start` up to `stop` or the first step
/// that is not fmi2OK: (the time it ended at, that status).
fn held_torque(fmu: &Fmu, torque: f64, start: f64, stop: f64) -> (f64, i32) {
    let h = 1e-3;
    let mut k = 0;
    while start + (k as f64) * h < stop - 1e-9 {
        let t = start + k as f64 * h;
        assert_eq!(fmu.set_real(vr::TORQUE, torque), OK);
        let status = fmu.step(t, h);
        if status != OK {
            return (t, status);
        }
        k += 1;
    }
    (start + k as f64 * h, OK)
}

/// The engines' scenario: the paper's arm alone under 8 N m. The hub passes 0.8 omega_clamped[1]
/// at 5.921 s (hub_speed, soft), the unstiffened beam then softens and bends past 0.1 L at
/// 7.369 s (small_deflection, soft: reported although hub_speed is still in force), and the step
/// to 7.692 s would bend it past 0.5 L (tip_deflection_limit, hard): fmi2Discard, the FMU stays
/// at 7.691 s and can be taken back with fmi2SetFMUstate or reset.
#[test]
fn each_breach_is_reported_when_entered_and_a_hard_limit_refuses_the_step() {
    let fmu = Fmu::instantiate(INTERFACE.guid).unwrap();
    fmu.initialize();
    assert_eq!(fmu.get_real(vr::TIP_DEFLECTION_LIMIT), 0.5);
    let (end, status) = held_torque(&fmu, 8.0, 0.0, 7.0);
    assert_eq!(
        (status, fmu.soft_breaches()),
        (OK, vec!["hub_speed".to_string()])
    );
    assert!((end - 7.0).abs() < 1e-9);
    let b = &fmu.breaches()[0];
    assert_eq!((b.2, b.1), (WARNING, false), "{b:?}");
    assert!(b.3.starts_with("fmi2DoStep: at t = 5.921,"), "{b:?}");
    let category = fmu
        .log
        .entries()
        .iter()
        .find(|e| e.message == b.3)
        .unwrap()
        .category
        .clone();
    assert_eq!(category, "logStatusWarning");
    let mut saved = std::ptr::null_mut();
    assert_eq!(fmi2GetFMUstate(fmu.c, &mut saved), OK);
    let theta_saved = fmu.get_real(vr::THETA);

    let (failed_at, status) = held_torque(&fmu, 8.0, end, 8.0);
    assert_eq!(status, DISCARD);
    assert!((failed_at - 7.691).abs() < 1e-9, "{failed_at}");
    assert_eq!(fmu.soft_breaches(), ["hub_speed", "small_deflection"]);
    let hard = fmu.breaches().pop().unwrap();
    assert_eq!(
        (hard.0.as_str(), hard.1, hard.2),
        ("tip_deflection_limit", true, DISCARD)
    );
    assert!(
        hard.3
            .contains("exceeds tip_deflection_limit x L = 0.6000 m"),
        "{}",
        hard.3
    );
    // Refused, not taken: the FMU is at the start of the step, inside the limit, and says so.
    assert!((last_successful_time(&fmu) - failed_at).abs() < 1e-12);
    assert!(fmu.get_real(vr::TIP_DEFLECTION).abs() <= 0.6);
    let mut terminated = 0;
    assert_eq!(fmi2GetBooleanStatus(fmu.c, 3, &mut terminated), OK);
    assert_eq!(
        terminated, 1,
        "fmi2Terminated: the slave cannot go on from here"
    );
    assert_eq!(fmu.step(failed_at, 1e-3), ERROR);
    assert!(
        fmu.last_message().contains("tip_deflection_limit"),
        "{}",
        fmu.last_message()
    );
    // Usable: back to the saved state, the same motion again, the same breaches again.
    assert_eq!(fmi2SetFMUstate(fmu.c, saved), OK);
    assert_eq!(fmu.get_real(vr::THETA), theta_saved);
    assert_eq!(fmi2GetBooleanStatus(fmu.c, 3, &mut terminated), OK);
    assert_eq!(terminated, 0);
    let before = fmu.breaches().len();
    let (again, status) = held_torque(&fmu, 8.0, end, 8.0);
    assert_eq!((status, again), (DISCARD, failed_at));
    let again_reported: Vec<_> = fmu.breaches().into_iter().skip(before).collect();
    assert_eq!(
        again_reported.len(),
        2,
        "small_deflection and the limit again: {again_reported:?}"
    );
    assert_eq!(fmi2FreeFMUstate(fmu.c, &mut saved), OK);
    assert_eq!(fmi2Reset(fmu.c), OK);
    fmu.initialize();
    assert_eq!(held_torque(&fmu, 8.0, 0.0, 0.01), (0.01, OK));
}

/// The other scenario: under 1e6 N m the first 1 ms step bends the tip past 0.1 L and spins the
/// hub past 0.8 omega_clamped[1] (both reported, neither masking the other); the step from
/// 0.001 s would pass 0.5 L, and is refused with fmi2Discard.
#[test]
fn a_huge_torque_is_refused_at_the_hard_limit() {
    let fmu = Fmu::instantiate(INTERFACE.guid).unwrap();
    fmu.initialize();
    let (at, status) = held_torque(&fmu, 1e6, 0.0, 1.0);
    assert_eq!((at, status), (1e-3, DISCARD), "{:?}", fmu.messages());
    assert_eq!(fmu.soft_breaches(), ["small_deflection", "hub_speed"]);
    assert!(fmu
        .last_message()
        .contains("hard validity limit tip_deflection_limit"));
}

/// tip_deflection_limit is the hard limit as a fraction of L: at 0.2 the 8 N m run is refused at
/// the first step that would bend the tip past 0.2 L, by the outputs.
#[test]
fn the_tip_deflection_limit_is_the_parameter() {
    let fmu = Fmu::instantiate(INTERFACE.guid).unwrap();
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert_eq!(fmu.set_real(vr::TIP_DEFLECTION_LIMIT, bad), ERROR);
        assert!(fmu.last_message().contains("tip_deflection_limit"));
        assert_eq!(fmi2Reset(fmu.c), OK);
    }
    assert_eq!(fmu.set_real(vr::TIP_DEFLECTION_LIMIT, 0.2), OK);
    fmu.initialize();
    let limit = 0.2 * 1.2;
    let h = 1e-3;
    let mut peak: f64 = 0.0;
    for k in 0..8000 {
        let t = k as f64 * h;
        assert_eq!(fmu.set_real(vr::TORQUE, 8.0), OK);
        match fmu.step(t, h) {
            OK => peak = peak.max(fmu.get_real(vr::TIP_DEFLECTION).abs()),
            DISCARD => {
                assert!(peak <= limit, "{peak}");
                let m = fmu.last_message();
                assert!(m.contains("tip_deflection_limit x L = 0.2400 m"), "{m}");
                // The deflection it would have reached, beyond 0.2 L.
                let w: f64 = m
                    .split("|w(L)| = ")
                    .nth(1)
                    .unwrap()
                    .split(' ')
                    .next()
                    .unwrap()
                    .parse()
                    .unwrap();
                assert!(w > limit && w < 0.5 * 1.2, "{w}");
                assert!(t > 7.369 && t < 7.691, "{t}");
                return;
            }
            other => panic!("{other}: {:?}", fmu.messages()),
        }
    }
    panic!("no refusal at 0.2 L: peak {peak}");
}

/// Model Exchange: the same rules at fmi2CompletedIntegratorStep (soft: logged, fmi2OK, reported
/// again after leaving; hard: terminateSimulation), and fmi2GetDerivatives refuses a state past a
/// hard limit with fmi2Discard (once logged however often it is asked), and answers again once
/// the state is back inside.
#[test]
fn model_exchange_reports_soft_breaches_and_refuses_hard_ones() {
    let fmu = Fmu::instantiate_me(INTERFACE.guid).unwrap();
    fmu.start_continuous_time();
    let omega_1 = fmu.get_real(vr::OMEGA_CLAMPED_1);
    let completed = |fmu: &Fmu| {
        let (mut event, mut terminate) = (7, 7);
        let status = fmi2CompletedIntegratorStep(fmu.c, 1, &mut event, &mut terminate);
        (status, event, terminate)
    };
    let spinning = [0.0, 0.0, 0.0, 0.9 * omega_1, 0.0, 0.0];
    let rest = [0.0; 6];
    // delta_1 = 0.2 bends the tip by 0.2 phi_1(1): between 0.1 L and 0.5 L with both soft rules.
    let bent = [0.0, 0.2, 0.0, 0.9 * omega_1, 0.0, 0.0];
    let broken = [0.0, 0.5, 0.0, 0.0, 0.0, 0.0];
    let mut t = 0.0;
    let mut go = |x: &[f64]| {
        t += 1e-3;
        assert_eq!(fmi2SetTime(fmu.c, t), OK);
        assert_eq!(fmu.set_states(x), OK);
    };
    for x in [spinning, spinning, rest, spinning, bent] {
        go(&x);
        assert_eq!(fmu.derivatives(6).len(), 6);
        assert_eq!(completed(&fmu), (OK, 0, 0));
    }
    assert_eq!(
        fmu.soft_breaches(),
        ["hub_speed", "hub_speed", "small_deflection"]
    );
    assert!(fmu.breaches().iter().all(|b| b.2 == WARNING));
    go(&broken);
    let mut dx = [0.0; 6];
    for _ in 0..3 {
        assert_eq!(fmi2GetDerivatives(fmu.c, dx.as_mut_ptr(), 6), DISCARD);
    }
    let hard: Vec<_> = fmu.breaches().into_iter().filter(|b| b.1).collect();
    assert_eq!(hard.len(), 1, "{hard:?}");
    assert!(hard[0].3.starts_with("fmi2GetDerivatives") && hard[0].2 == DISCARD);
    assert_eq!(completed(&fmu), (OK, 0, 1));
    assert!(fmu.last_message().contains("terminateSimulation"));
    // A solver that goes back to a state inside goes on.
    go(&rest);
    assert_eq!(fmu.derivatives(6).len(), 6);
    assert_eq!(completed(&fmu), (OK, 0, 0));
}

/// Regression: a beam length inside its range (L > 0) but so small that the mass matrix
/// underflows must not make the frequencies' Cholesky factorization panic (fmi2Fatal). Both FMUs
/// refuse it with fmi2Error naming the rule, and the instance can be reset.
#[test]
fn an_underflowing_mass_matrix_is_an_error_not_a_panic() {
    use flexarm_fmu::interface::arm_controller;
    for (guid, l) in [
        (INTERFACE.guid, vr::L),
        (arm_controller::INTERFACE.guid, arm_controller::vr::L),
    ] {
        let fmu = Fmu::instantiate(guid).unwrap();
        assert_eq!(fmu.set_real(l, 7.3e-304), OK);
        assert_eq!(fmu.setup(None, 0.0, None), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), ERROR);
        assert!(
            fmu.last_message().contains("is not positive definite"),
            "{}",
            fmu.last_message()
        );
        assert_eq!(fmi2Reset(fmu.c), OK);
    }
}
