//! The default configuration (model = full) never diverges inside its validity range: over
//! random arms, options and torque histories, a step never fails before the FMU has warned that
//! the state left the range (tip deflection above 0.1 L, or a hub speed near the unstiffened
//! beam's buckling), and without such a warning every step is fmi2OK and the energy balance
//! holds. The paper's equations (model = 1), which the same sweep drives to failures, are
//! warned about first too.

mod common;

use common::*;
use flexarm_fmu::interface::flexible_arm::{vr, INTERFACE};

struct Outcome {
    first_warning: Option<f64>,
    failure: Option<f64>,
    /// Worst |E(t) - E(0) - work of the torque - work of gravity| over the run, and the largest E.
    energy_error: f64,
    energy_scale: f64,
}

fn run(rng: &mut Rng, model: Option<i32>) -> (Outcome, String) {
    let fmu = Fmu::instantiate(INTERFACE.guid).unwrap();
    let mut draw = |lo: f64, hi: f64| lo + (hi - lo) * rng.next();
    let params = [
        // Light hubs often: there the paper's equations run away.
        (vr::J_H, 5.0 * draw(0.0, 1.0).powi(3)),
        (vr::M_BEAM, draw(0.1, 1.0)),
        (vr::M_PAYLOAD, draw(0.0, 0.5)),
        (vr::J_PAYLOAD, draw(0.0, 0.005)),
        (vr::L, draw(0.6, 2.0)),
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
    let h = 1e-3;
    let mut outcome = Outcome {
        first_warning: None,
        failure: None,
        energy_error: 0.0,
        energy_scale: 0.0,
    };
    let e0 = fmu.get_real(vr::ENERGY);
    let (mut work, mut theta) = (0.0, fmu.get_real(vr::THETA));
    for k in 0..2000 {
        let t = k as f64 * h;
        // Held over the step, as a master does: the work is T (theta(t + h) - theta(t)).
        let torque = bias + torque_amplitude * (frequency * t).sin();
        assert_eq!(fmu.set_real(vr::TORQUE, torque), OK);
        match fmu.step(t, h) {
            OK => {}
            WARNING => {
                outcome.first_warning.get_or_insert(t + h);
            }
            _ => {
                outcome.failure = Some(t);
                break;
            }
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

#[test]
fn the_default_model_fails_only_after_warning_and_keeps_its_energy_balance() {
    let mut rng = Rng(2026);
    let (mut quiet, mut warned) = (0, 0);
    for _ in 0..40 {
        let (o, config) = run(&mut rng, None);
        match o.first_warning {
            None => {
                quiet += 1;
                assert_eq!(o.failure, None, "failed without warning: {config}");
                assert!(
                    o.energy_error <= 1e-5 * o.energy_scale.max(1e-6),
                    "energy created: {} of {} ({config})",
                    o.energy_error,
                    o.energy_scale
                );
            }
            Some(w) => {
                warned += 1;
                if let Some(f) = o.failure {
                    assert!(w <= f, "failed at {f} before the warning at {w}: {config}");
                }
            }
        }
    }
    eprintln!("default model: {quiet} runs inside the range, {warned} warned");
    assert!(
        quiet >= 10 && warned >= 3,
        "{quiet} / {warned}: the sweep must cover both"
    );
}

#[test]
fn the_paper_equations_fail_only_after_warning() {
    let mut rng = Rng(2026);
    let mut failures = 0;
    for _ in 0..40 {
        let (o, config) = run(&mut rng, Some(1));
        if let Some(f) = o.failure {
            failures += 1;
            let w = o
                .first_warning
                .unwrap_or_else(|| panic!("no warning before {f}: {config}"));
            assert!(w <= f, "failed at {f} before the warning at {w}: {config}");
        }
    }
    eprintln!("paper model: {failures} of 40 runs failed, each after a warning");
}

/// Found by fuzzing: a beam length inside its range (L > 0) but so small that the mass matrix
/// underflows made the frequencies' Cholesky factorization panic (fmi2Fatal). Both FMUs now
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
