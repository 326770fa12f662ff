//! The arm's equations against independent truth: conservation laws, the linearized
//! eigenvalues, the clamped limit and the rigid-body limit. The model core is driven directly
//! with the FMU's own integrator.

use flexarm_fmu::arm::{ArmDynamics, ArmMatrices, ArmParams, ModelVariant};
use flexarm_fmu::integrator::{Dopri5, OdeSystem, Tolerance};

/// Runs the arm from `y` for `steps` steps of `h` with the torque held at `torque`.
fn run(dynamics: &mut ArmDynamics, y: &mut [f64], torque: f64, h: f64, steps: usize, rtol: f64) {
    dynamics.torque = torque;
    let mut solver = Dopri5::new(y.len());
    for i in 0..steps {
        solver
            .advance(
                &*dynamics,
                y,
                i as f64 * h,
                (i + 1) as f64 * h,
                Tolerance::from_rtol(rtol),
            )
            .unwrap();
    }
}

/// A swinging, vibrating arm: a torque pulse, then free motion.
fn excited(variant: ModelVariant, params: &ArmParams) -> (ArmDynamics, Vec<f64>) {
    let mut dynamics = ArmDynamics::new(params, variant).unwrap();
    let mut y = vec![0.0; dynamics.state_len()];
    run(&mut dynamics, &mut y, 20.0, 1e-3, 200, 1e-10);
    (dynamics, y)
}

#[test]
fn full_model_conserves_energy_to_1e_8_over_10_s() {
    let (mut dynamics, mut y) = excited(ModelVariant::Full, &ArmParams::paper());
    assert!(
        y[1].abs() > 1e-3,
        "the pulse must leave the beam vibrating: {y:?}"
    );
    let e0 = dynamics.energy(&y);
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        run(&mut dynamics, &mut y, 0.0, 1e-3, 100, 1e-11);
        worst = worst.max((dynamics.energy(&y) - e0).abs() / e0);
    }
    assert!(worst < 1e-8, "relative energy drift {worst:e}");
}

/// The paper's equations with T = 0: dE/dt = theta'^2 delta'^T Mw delta. Integrate that power
/// alongside the motion and compare with the change of E.
#[test]
fn paper_model_satisfies_its_own_power_balance() {
    struct WithWork<'a>(&'a ArmDynamics);
    impl OdeSystem for WithWork<'_> {
        fn dim(&self) -> usize {
            self.0.state_len() + 1
        }
        fn rhs(&self, y: &[f64], dy: &mut [f64]) {
            let n = self.0.state_len();
            self.0.rhs(&y[..n], &mut dy[..n]);
            dy[n] = self.0.spurious_power(&y[..n]);
        }
    }
    let (mut dynamics, y0) = excited(ModelVariant::Paper, &ArmParams::paper());
    dynamics.torque = 0.0;
    let e0 = dynamics.energy(&y0);
    let mut y = y0.clone();
    y.push(0.0);
    let sys = WithWork(&dynamics);
    let mut solver = Dopri5::new(y.len());
    let mut max_work: f64 = 0.0;
    for i in 0..1000 {
        solver
            .advance(
                &sys,
                &mut y,
                i as f64 * 1e-2,
                (i + 1) as f64 * 1e-2,
                Tolerance::from_rtol(1e-11),
            )
            .unwrap();
        let n = dynamics.state_len();
        let balance = dynamics.energy(&y[..n]) - e0 - y[n];
        max_work = max_work.max(y[n].abs());
        assert!(
            balance.abs() < 1e-9 * e0,
            "t = {}: E - E0 - W = {balance:e}",
            (i + 1) as f64 * 1e-2
        );
    }
    // The truncation really does inject power: otherwise this test would prove nothing.
    assert!(
        max_work > 1e-7 * e0,
        "spurious work {max_work:e} of E0 = {e0}"
    );
}

#[test]
fn angular_momentum_rate_is_the_torque_in_both_variants() {
    for variant in [ModelVariant::Paper, ModelVariant::Full] {
        let mut dynamics = ArmDynamics::new(&ArmParams::paper(), variant).unwrap();
        let mut y = vec![0.0; dynamics.state_len()];
        run(&mut dynamics, &mut y, 3.0, 1e-3, 2000, 1e-10);
        let momentum = dynamics.angular_momentum(&y);
        assert!(
            (momentum - 3.0 * 2.0).abs() < 1e-9 * 6.0,
            "{variant:?}: {momentum}"
        );
    }
}

/// A stiff beam is a rigid one: theta = T t^2 / (2 M11).
#[test]
fn stiff_beam_follows_the_rigid_body_parabola() {
    let params = ArmParams {
        ei: 6e6,
        ..ArmParams::paper()
    };
    let m11 = ArmMatrices::new(&params).mass[(0, 0)];
    let mut dynamics = ArmDynamics::new(&params, ModelVariant::Paper).unwrap();
    let mut y = vec![0.0; dynamics.state_len()];
    let torque = 2.0;
    for k in 1..=10 {
        run(&mut dynamics, &mut y, torque, 1e-3, 100, 1e-10);
        let t = k as f64 * 0.1;
        let rigid = torque * t * t / (2.0 * m11);
        // Elastic lag of order (coupling / stiffness) * torque: ~1e-7 rad at EI = 6e6.
        assert!(
            (y[0] - rigid).abs() < 1e-6 * rigid.max(1e-3),
            "t = {t}: {} vs {rigid}",
            y[0]
        );
    }
}

/// The core is written for any number of modes: one, two and four, each conserving energy in
/// the full model and converging to the clamped frequencies of its own matrices.
/// For any number of modes, the simulated motion is the linear theory's: with the hub held
/// (J_h huge), a beam released from rest in the first clamped mode shape (the first eigenvector
/// of (K, Mee), computed here by nalgebra) vibrates as delta0 cos(omega_1 t), omega_1 from the
/// same eigenproblem; the full model conserves energy meanwhile.
#[test]
fn any_number_of_modes() {
    use nalgebra::{DVector, SymmetricEigen};
    for a in [vec![1.42], vec![1.42, 4.11], vec![1.42, 4.11, 7.2, 10.3]] {
        let n = a.len();
        let params = ArmParams {
            a: a.clone(),
            j_h: 1e9,
            ..ArmParams::paper()
        };
        let mats = ArmMatrices::new(&params);
        let (mee, k) = (mats.mass_ee(), mats.stiffness_used(true));
        let l = mee.clone().cholesky().unwrap();
        let l_inv = l.l().try_inverse().unwrap();
        let eig = SymmetricEigen::new(&l_inv * &k * l_inv.transpose());
        let first = eig.eigenvalues.imin();
        let omega = eig.eigenvalues[first].sqrt();
        let shape: DVector<f64> = l_inv.transpose() * eig.eigenvectors.column(first);
        let delta0 = &shape * (1e-3 / shape[0]);
        let dynamics = ArmDynamics::new(&params, ModelVariant::Paper).unwrap();
        let mut y = vec![0.0; dynamics.state_len()];
        y[1..=n].copy_from_slice(delta0.as_slice());
        let period = 2.0 * std::f64::consts::PI / omega;
        let h = period / 40.0;
        let mut solver = Dopri5::new(y.len());
        for i in 0..80 {
            let t = (i + 1) as f64 * h;
            solver
                .advance(&dynamics, &mut y, t - h, t, Tolerance::from_rtol(1e-11))
                .unwrap();
            for j in 0..n {
                let want = delta0[j] * (omega * t).cos();
                assert!(
                    (y[1 + j] - want).abs() < 1e-7 * 1e-3,
                    "{n} modes, delta_{} at t = {t}: {} vs {want}",
                    j + 1,
                    y[1 + j]
                );
            }
        }
        assert!((omega - mats.clamped_frequencies(true)[0]).abs() < 1e-9 * omega);
        let (mut full, mut y) = excited(
            ModelVariant::Full,
            &ArmParams {
                a,
                ..ArmParams::paper()
            },
        );
        let e0 = full.energy(&y);
        run(&mut full, &mut y, 0.0, 1e-3, 1000, 1e-11);
        assert!((full.energy(&y) - e0).abs() < 1e-8 * e0, "{n} modes");
    }
}
