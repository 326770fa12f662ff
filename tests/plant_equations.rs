//! The FlexibleArm FMU's equations, through its parameters, against independent truth: the momentum
//! balance, the energy balance, the textbook cantilever, the modal damping, the frequency equation.

use flexarm_fmu::interface::flexible_arm::{vr, INTERFACE};
use flexarm_fmu::test_kit::fmi2::*;

#[test]
fn open_loop_constant_torque_matches_the_momentum_balance() {
    let fmu = Fmu::plant();
    fmu.initialize();
    let t = fmu.run_torque(0.0, 1e-3, 1500, |_| 2.0);
    assert_eq!(fmu.get_real(vr::TIME), t);
    // d(angular momentum)/dt = T exactly, whatever the beam does.
    assert!((fmu.get_real(vr::ANGULAR_MOMENTUM) - 2.0 * 1.5).abs() < 1e-8);
    assert!(
        fmu.get_real(vr::DELTA_1) < 0.0,
        "the beam lags behind an accelerating hub"
    );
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
        let fmu = Fmu::plant();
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
    let fmu = Fmu::plant();
    fmu.initialize();
    let mut model = 0;
    assert_eq!(fmi2GetInteger(fmu.c, &vr::MODEL, 1, &mut model), OK);
    assert_eq!(model, 2, "the default model is full");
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
        let fmu = Fmu::plant();
        assert_eq!(fmu.set_integer(vr::MODEL, model), OK);
        assert_eq!(fmu.set_real(vr::THETA_DOT_START, 15.0), OK);
        assert_eq!(fmu.setup(Some(1e-10), 0.0, None), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
        fmu.run_torque(0.0, 1e-3, 500, |_| 10.0);
        let got = fmu.reals(INTERFACE.states);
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

/// The physics options reach the equations through the FMU's parameters: gravity gives the
/// textbook static deflection of a cantilever under its weight and the payload's, geometric
/// stiffening keeps a fast-spinning arm from the softening the plain equations show, the
/// initial modal state is the one set.
#[test]
fn gravity_stiffening_and_initial_deflection_reach_the_equations() {
    // Hub held (huge J_h), damped to settle: w(L) = -(q L^4 / 8EI + P L^3 / 3EI) = -16.481 mm.
    let fmu = Fmu::plant();
    for (r, v) in [
        (vr::J_H, 1e12),
        (vr::G, 9.81),
        (vr::ZETA_1, 0.5),
        (vr::ZETA_2, 0.5),
    ] {
        assert_eq!(fmu.set_real(r, v), OK);
    }
    fmu.initialize();
    fmu.run_torque(0.0, 1e-2, 300, |_| 0.0);
    let (q, p, l, ei) = (0.2 * 9.81 / 1.2, 0.1 * 9.81, 1.2f64, 60.0);
    let textbook = -(q * l.powi(4) / (8.0 * ei) + p * l.powi(3) / (3.0 * ei));
    let w = fmu.get_real(vr::TIP_DEFLECTION);
    assert!((w / textbook - 1.0).abs() < 1e-3, "{w} vs {textbook}");
    assert!(fmu.get_real(vr::TIP_VELOCITY).abs() < 1e-6);

    // 5 N m held for 12 s on J_h = 2 spins the hub past the first clamped frequency.
    let peak = |stiffening: i32| {
        let fmu = Fmu::plant();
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
    let fmu = Fmu::plant();
    assert_eq!(fmu.set_real(vr::DELTA_START_2, 1e-4), OK);
    assert_eq!(fmu.set_real(vr::DELTA_DOT_START_1, -0.01), OK);
    fmu.initialize();
    assert_eq!(
        fmu.reals(INTERFACE.states),
        [0.0, 0.0, 1e-4, 0.0, -0.01, 0.0]
    );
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
        let fmu = Fmu::plant();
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
        let fmu = Fmu::plant();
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
