//! The Co-Simulation stepper pinned: one plant fmi2DoStep is the integrator called directly with
//! the experiment's tolerance, bit for bit; the error norm is the RMS over the components; the
//! step counts of reference runs; and the cheap pair for tiny communication steps, chosen by its
//! own error estimate, keeps the closed loop within the tolerance of a tight reference.

use flexarm_fmu::arm::{ArmDynamics, ArmParams, ModelVariant};
use flexarm_fmu::integrator::{Dopri5, OdeSystem, Tolerance};
use flexarm_fmu::interface::{
    arm_controller, flexible_arm, ARM_CONTROLLER_MODES, FLEXIBLE_ARM_MODES,
};
use flexarm_fmu::test_kit::fmi2::*;
use flexarm_fmu::test_kit::vrs::measured;
use flexible_arm::vr;

/// A hub PD law towards pi/2 from the state (theta, ..., theta_dot, ...): a closed loop without
/// the controller FMU, stable with or without joint inertia.
fn pd_torque(x: &[f64]) -> f64 {
    let d = x.len() / 2;
    8.0 * (std::f64::consts::FRAC_PI_2 - x[0]) - 4.0 * x[d]
}

fn variant(model: i32) -> ModelVariant {
    ModelVariant::from_fmi(model).unwrap()
}

/// The plant FMU (two modes) set up with this model, J_h and tolerance, initialized.
fn plant(model: i32, j_h: f64, rtol: Option<f64>) -> Fmu {
    let fmu = Fmu::instantiate(flexible_arm::INTERFACE.guid).unwrap();
    assert_eq!(fmu.set_integer(vr::MODEL, model), OK);
    assert_eq!(fmu.set_real(vr::J_H, j_h), OK);
    assert_eq!(fmu.setup(rtol, 0.0, None), OK);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
    fmu
}

/// Each fmi2DoStep of the plant leaves the state the integrator reaches when called directly
/// on the same equations from the same state with `Tolerance::from_rtol` of the experiment's
/// tolerance (the DefaultExperiment's without one): the same bits, step after step, on both
/// models, at a tolerance given and not, at 1 ms (several internal steps a call) and at 2 us
/// (the cheap pair's range). A tolerance scaled on its way to the integrator fails here.
#[test]
fn a_plant_step_is_the_integrator_called_directly_with_the_experiment_tolerance() {
    let states = flexible_arm::INTERFACE.states;
    for model in [1, 2] {
        for rtol in [None, Some(1e-4), Some(1e-9)] {
            for (j_h, h, steps) in [(2.0, 1e-3, 300), (0.0, 2e-6, 2000)] {
                let fmu = plant(model, j_h, rtol);
                let params = ArmParams {
                    j_h,
                    ..ArmParams::paper()
                };
                let mut dynamics = ArmDynamics::new(&params, variant(model)).unwrap();
                let mut solver = Dopri5::new(dynamics.dim());
                let tol =
                    Tolerance::from_rtol(rtol.unwrap_or(flexible_arm::INTERFACE.default_tolerance));
                let mut y = fmu.reals(states);
                for i in 0..steps {
                    let t = i as f64 * h;
                    let torque = pd_torque(&y);
                    assert_eq!(fmu.set_real(vr::TORQUE, torque), OK);
                    let status = fmu.step(t, h);
                    assert!(status == OK || status == WARNING, "{:?}", fmu.messages());
                    dynamics.torque = torque;
                    solver.advance(&dynamics, &mut y, t, t + h, tol).unwrap();
                    let x = fmu.reals(states);
                    let bits = |v: &[f64]| v.iter().map(|a| a.to_bits()).collect::<Vec<_>>();
                    assert_eq!(
                        bits(&x),
                        bits(&y),
                        "model {model}, rtol {rtol:?}, J_h {j_h}, h {h}: step {i} differs"
                    );
                }
                if h < 1e-5 {
                    assert!(solver.cheap_accepted > 0, "the cheap pair is exercised");
                }
            }
        }
    }
}

/// y'' = -w^2 y, and `idle` more components that stay at zero.
struct Oscillator {
    w: f64,
    idle: usize,
}

impl OdeSystem for Oscillator {
    fn dim(&self) -> usize {
        2 + self.idle
    }
    fn rhs(&self, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = -self.w * self.w * y[0];
        for d in &mut dy[2..] {
            *d = 0.0;
        }
    }
}

/// (accepted, rejected) trial steps over 0..10 in one call, and y(10).
fn oscillate(idle: usize, rtol: f64) -> ((u64, u64), f64) {
    let sys = Oscillator { w: 10.0, idle };
    let mut solver = Dopri5::new(sys.dim());
    let mut y = vec![0.0; sys.dim()];
    y[0] = 1.0;
    solver
        .advance(&sys, &mut y, 0.0, 10.0, Tolerance::from_rtol(rtol))
        .unwrap();
    ((solver.accepted, solver.rejected), y[0])
}

/// The error norm is the root mean square over the components: two components that carry no
/// error halve the mean square of a two-component oscillator, which is the same as the tolerance
/// scaled by sqrt(2) on the oscillator alone. The largest component (max norm) would ignore
/// them and take the steps of the unscaled tolerance, which differ.
#[test]
fn the_error_norm_is_the_rms_over_the_components() {
    let rtol = 1e-7;
    let (padded, y_padded) = oscillate(2, rtol);
    let (scaled, y_scaled) = oscillate(0, rtol * 2f64.sqrt());
    let (unscaled, _) = oscillate(0, rtol);
    assert_eq!(padded, scaled);
    assert!(
        (y_padded - y_scaled).abs() < 1e-12,
        "{y_padded} vs {y_scaled}"
    );
    assert_ne!(padded, unscaled, "the comparison must tell the norms apart");
    assert!((y_padded - (10.0f64 * 10.0).cos()).abs() < 1e-5);
}

/// Counts of the reference runs: the plant of two modes under the PD law for 1 s at the paper's
/// communication steps, its equations called directly at the default tolerance. Recorded from
/// the stepper as it stands (the Dormand-Prince counts of the first two are those of
/// Dormand-Prince alone, the cheap pair never taken there); they change with the error norm,
/// the tolerance's scaling, the step-size controller, the landing rule or the cheap pair's
/// selection. (accepted, rejected, cheap accepted, cheap rejected, evaluations).
#[test]
fn the_step_counts_of_the_reference_runs() {
    let cases: [(i32, f64, f64, [u64; 5]); 4] = [
        (2, 2.0, 1e-3, [1052, 0, 0, 0, 7312]),
        (1, 0.0, 2e-4, [5000, 0, 0, 2, 35004]),
        (2, 0.0, 2e-6, [113, 0, 499887, 0, 1500452]),
        (1, 0.0, 2e-6, [160, 0, 499840, 0, 1500640]),
    ];
    for (model, j_h, h, expected) in cases {
        let params = ArmParams {
            j_h,
            ..ArmParams::paper()
        };
        let mut dynamics = ArmDynamics::new(&params, variant(model)).unwrap();
        let mut solver = Dopri5::new(dynamics.dim());
        let mut y = vec![0.0; dynamics.dim()];
        let steps = (1.0 / h).round() as usize;
        for i in 0..steps {
            dynamics.torque = pd_torque(&y);
            let t = i as f64 * h;
            solver
                .advance(&dynamics, &mut y, t, t + h, Tolerance::default())
                .unwrap();
        }
        let counts = [
            solver.accepted,
            solver.rejected,
            solver.cheap_accepted,
            solver.cheap_rejected,
            solver.evaluations,
        ];
        eprintln!("model {model}, J_h {j_h}, h {h}: {counts:?}");
        assert_eq!(counts, expected, "model {model}, J_h {j_h}, h {h}");
    }
}

/// The closed loop through both FMUs (the plant on `model`, the controller on `law`), N modes,
/// the plant at this tolerance: the plant's state every `every` steps.
fn closed_loop(
    n: usize,
    model: i32,
    j_h: f64,
    law: i32,
    h: f64,
    t_end: f64,
    rtol: Option<f64>,
) -> Vec<Vec<f64>> {
    let (p_if, c_if) = (FLEXIBLE_ARM_MODES[n - 1], ARM_CONTROLLER_MODES[n - 1]);
    let plant = Fmu::instantiate(p_if.guid).unwrap();
    let controller = Fmu::instantiate(c_if.guid).unwrap();
    assert_eq!(plant.set_integer(vr::MODEL, model), OK);
    assert_eq!(plant.set_real(vr::J_H, j_h), OK);
    assert_eq!(controller.set_real(arm_controller::vr::J_H, j_h), OK);
    assert_eq!(controller.set_integer(arm_controller::vr::LAW, law), OK);
    assert_eq!(plant.setup(rtol, 0.0, None), OK);
    assert_eq!(fmi2EnterInitializationMode(plant.c), OK);
    assert_eq!(fmi2ExitInitializationMode(plant.c), OK);
    controller.initialize();
    let (outs, ins) = measured(p_if, c_if);
    let steps = (t_end / h).round() as usize;
    let every = (steps / 200).max(1);
    let mut samples = Vec::new();
    let mut y = vec![0.0; outs.len()];
    for k in 0..steps {
        let t = k as f64 * h;
        let mut torque = 0.0;
        let vr_t = arm_controller::vr::TORQUE;
        let vr_p = vr::TORQUE;
        let s = fmi2GetReal(plant.c, outs.as_ptr(), outs.len(), y.as_mut_ptr())
            | fmi2SetReal(controller.c, ins.as_ptr(), ins.len(), y.as_ptr())
            | fmi2GetReal(controller.c, &vr_t, 1, &mut torque)
            | fmi2SetReal(plant.c, &vr_p, 1, &torque);
        assert_eq!(s, OK);
        let status = plant.step(t, h);
        assert!(status == OK || status == WARNING, "{:?}", plant.messages());
        assert_eq!(controller.step(t, h), OK);
        if (k + 1) % every == 0 {
            samples.push(plant.reals(p_if.states));
        }
    }
    samples
}

/// The largest error of a run against a tight one, each component's error over the default
/// tolerance's scale of that component (atol + rtol times its largest magnitude in the run).
fn scaled_error(run: &[Vec<f64>], reference: &[Vec<f64>]) -> f64 {
    let tol = Tolerance::default();
    let dim = reference[0].len();
    let mut worst = 0.0f64;
    for i in 0..dim {
        let amplitude = reference.iter().map(|x| x[i].abs()).fold(0.0, f64::max);
        let scale = tol.atol + tol.rtol * amplitude;
        for (a, b) in run.iter().zip(reference) {
            worst = worst.max((a[i] - b[i]).abs() / scale);
        }
    }
    worst
}

/// Tiny communication steps take the cheap pair and stay within the tolerance: the paper's
/// J_h = 0 composite case at 2 us on both models, and the eight-mode arm (J_h = 2: without joint
/// inertia its composite loop needs a finer design than the default) at 2 us, each against the
/// same loop with the plant at rtol = 1e-12, sampled 200 times over the run.
#[test]
fn tiny_steps_stay_within_the_tolerance_of_a_tight_reference() {
    for (n, model, j_h, t_end) in [(2, 1, 0.0, 1.0), (2, 2, 0.0, 1.0), (8, 2, 2.0, 0.2)] {
        let h = 2e-6;
        let run = closed_loop(n, model, j_h, 2, h, t_end, None);
        let reference = closed_loop(n, model, j_h, 2, h, t_end, Some(1e-12));
        let e = scaled_error(&run, &reference);
        eprintln!("N = {n}, model {model}, h = {h:e}: error / tolerance = {e:.3e}");
        assert!(e <= 1.0, "N = {n}, model {model}: {e}");
    }
}
