//! The laws with the plant options against independent truths: the plant's own equations
//! (static balances by Newton on `ArmDynamics::rhs`, closed-loop simulation with the project's
//! integrator), a second eigenvalue computation, central differences, and bits recorded before
//! the options existed.

use super::super::*;
use crate::arm::{ArmDynamics, ArmParams, ModelVariant};
use crate::control::eig::eigenvalues;
use crate::integrator::{Dopri5, OdeSystem, Tolerance};
use nalgebra::{DMatrix, DVector};

fn arm(a: &[f64]) -> ArmParams {
    ArmParams {
        a: a.to_vec(),
        ..ArmParams::paper()
    }
}

fn design(a: &[f64], options: &PhysicsOptions) -> CompositeDesign {
    let mats = ArmMatrices::new(&arm(a));
    CompositeDesign::with_options(&mats, &ControlParams::paper(), options).unwrap()
}

fn gravity() -> PhysicsOptions {
    PhysicsOptions {
        g: 9.81,
        ..PhysicsOptions::default()
    }
}

fn all_options(n: usize) -> PhysicsOptions {
    PhysicsOptions {
        geometric_stiffening: true,
        zeta: (0..n).map(|j| 0.02 + 0.03 * j as f64).collect(),
        g: 9.81,
    }
}

/// Newton with a central-difference Jacobian on `f` (m equations in m unknowns), from `x`.
fn newton(x: &mut [f64], f: impl Fn(&[f64], &mut [f64])) {
    let m = x.len();
    let (mut r, mut rp, mut rm) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
    for _ in 0..30 {
        f(x, &mut r);
        let mut jac = DMatrix::zeros(m, m);
        for j in 0..m {
            let h = 1e-7 * x[j].abs().max(1e-4);
            let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
            xp[j] += h;
            xm[j] -= h;
            f(&xp, &mut rp);
            f(&xm, &mut rm);
            for i in 0..m {
                jac[(i, j)] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        let step = jac.lu().solve(&DVector::from_column_slice(&r)).unwrap();
        for (xi, s) in x.iter_mut().zip(step.iter()) {
            *xi -= s;
        }
        if step.norm() <= 1e-15 * DVector::from_column_slice(x).norm() {
            return;
        }
    }
}

/// The plant's static equilibrium at theta: (delta, T) with every acceleration zero.
fn plant_equilibrium(plant: &ArmDynamics, theta: f64) -> (Vec<f64>, f64) {
    let n = plant.n;
    let mut x = vec![0.0; n + 1];
    newton(&mut x, |x, r| {
        let mut p = plant.clone();
        p.torque = x[n];
        let mut y = vec![0.0; 2 * (n + 1)];
        y[0] = theta;
        y[1..=n].copy_from_slice(&x[..n]);
        let mut dy = vec![0.0; y.len()];
        p.rhs(&y, &mut dy);
        r.copy_from_slice(&dy[n + 1..]);
    });
    (x[..n].to_vec(), x[n])
}

/// The plant under the composite law, torque held over 1 ms steps as the FMUs run, from rest at
/// 0 to theta_ref for `seconds`; returns the final state.
fn closed_loop(
    plant: &mut ArmDynamics,
    d: &CompositeDesign,
    theta_ref: f64,
    seconds: f64,
) -> Vec<f64> {
    let n = plant.n;
    let mut y = vec![0.0; 2 * (n + 1)];
    let mut solver = Dopri5::new(y.len());
    let reference = Reference {
        theta: theta_ref,
        ..Reference::default()
    };
    let dt = 1e-3;
    for k in 0..(seconds / dt).round() as usize {
        let state = ArmMeasurement {
            theta: y[0],
            theta_dot: y[n + 1],
            delta: &y[1..=n],
            delta_dot: &y[n + 2..],
        };
        plant.torque = d.composite(reference, &state).unwrap();
        let t = k as f64 * dt;
        solver
            .advance(&*plant, &mut y, t, t + dt, Tolerance::from_rtol(1e-10))
            .unwrap();
    }
    y
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// With gravity compensated the hub settles at theta_ref and the beam at the plant's own static
/// sag (paper variant: the controller's model, so exactly). On the full variant the controller's
/// diagonal K misjudges the sag by K_d - K, and the fast law's push on that residue leaves
/// e = k_pf . (K_d - K) delta_s / (M11 k_p (1 + k_pf . h)), h = H22^-1 H21.
#[test]
fn compensated_gravity_holds_the_reference_at_the_plants_static_sag() {
    let a = [1.42, 4.11];
    let p = arm(&a);
    let mats = ArmMatrices::new(&p);
    let d = design(&a, &gravity());
    let theta_ref = 0.5;
    for variant in [ModelVariant::Paper, ModelVariant::Full] {
        let mut plant = ArmDynamics::with_options(&p, variant, &gravity()).unwrap();
        let y = closed_loop(&mut plant, &d, theta_ref, 10.0);
        let (sag, _) = plant_equilibrium(&plant, y[0]);
        let sag_err = norm(&[y[1] - sag[0], y[2] - sag[1]]) / norm(&sag);
        let e = theta_ref - y[0];
        let k_pf_h: f64 = d
            .k_pf
            .iter()
            .zip(&d.zeta_bar_gain)
            .map(|(a, b)| a * b)
            .sum();
        let k = mats.stiffness_used(variant == ModelVariant::Paper);
        let kd_minus_k =
            DMatrix::from_diagonal(&DVector::from_vec(d.spring_constants.clone())) - &k;
        let push = (DVector::from_vec(d.k_pf.clone()).transpose()
            * kd_minus_k
            * DVector::from_vec(sag.clone()))[0];
        let want = push / (d.m11 * d.params.k_p * (1.0 + k_pf_h));
        eprintln!(
            "gravity compensated, {variant:?}: e = {e:e} rad (analytic {want:e}), sag {sag:?}, \
             relative sag error {sag_err:e}, rates {:e}",
            norm(&y[3..])
        );
        assert!(sag_err < 1e-6, "{variant:?}: {sag_err:e}");
        match variant {
            ModelVariant::Paper => assert!(e.abs() < 1e-6, "{e:e}"),
            ModelVariant::Full => {
                assert!(
                    want.abs() > 1e-6,
                    "the full variant's offset should be visible"
                );
                assert!((e - want).abs() < 1e-3 * want.abs(), "{e:e} vs {want:e}")
            }
        }
    }
}

/// Without compensation (controller g = 0) the hub sags below the reference by
/// e = [g mg0 cos theta - g cos theta k_pf . G + g^2 sin theta cos theta G^T K_d^-1 G]
///     / (M11 k_p (1 + k_pf . h)),  theta = theta_ref - e,
/// from the static balance r = 0 with T = M11 k_p e + T_f, T_f = -k_pf . (K_d delta - h M11 k_p e).
#[test]
fn uncompensated_gravity_leaves_the_analytic_offset() {
    let a = [1.42, 4.11];
    let p = arm(&a);
    let mats = ArmMatrices::new(&p);
    let d = design(&a, &PhysicsOptions::default());
    let mut plant = ArmDynamics::with_options(&p, ModelVariant::Paper, &gravity()).unwrap();
    let theta_ref = 0.5;
    let y = closed_loop(&mut plant, &d, theta_ref, 10.0);
    let g = 9.81;
    let gd = &mats.gravity_delta;
    let k_pf_h: f64 = d
        .k_pf
        .iter()
        .zip(&d.zeta_bar_gain)
        .map(|(a, b)| a * b)
        .sum();
    let k_pf_g: f64 = d.k_pf.iter().zip(gd).map(|(a, b)| a * b).sum();
    let g_kinv_g: f64 = gd
        .iter()
        .zip(&d.spring_constants)
        .map(|(a, k)| a * a / k)
        .sum();
    let mut e = 0.0;
    for _ in 0..50 {
        let (sn, cs) = (theta_ref - e).sin_cos();
        e = (g * mats.gravity_theta * cs - g * cs * k_pf_g + g * g * sn * cs * g_kinv_g)
            / (d.m11 * d.params.k_p * (1.0 + k_pf_h));
    }
    let leading = g * mats.gravity_theta * (theta_ref - e).cos() / (d.m11 * d.params.k_p);
    let got = theta_ref - y[0];
    eprintln!("uncompensated gravity: e = {got:e} rad, analytic {e:e}, g mg0 cos / (M11 k_p) = {leading:e}");
    assert!(e > 0.0, "the hub hangs below the reference");
    assert!((got - e).abs() < 1e-6 * e, "{got:e} vs {e:e}");
}

/// With stiffening and gravity, at the plant's quasi-steady deflection delta* (delta'' = 0 at
/// delta' = 0 for the given theta, theta_dot, T: Newton on the plant's rhs) eta1 vanishes, so the
/// fast torque does too; the paper's zeta_bar (stiffening ignored) would not.
#[test]
fn fast_torque_vanishes_at_the_plants_quasi_steady_deflection() {
    for a in [&[1.42][..], &[1.42, 4.11][..], &[1.42, 4.11, 7.2][..]] {
        let n = a.len();
        let p = arm(a);
        let options = all_options(n);
        let plant = ArmDynamics::with_options(&p, ModelVariant::Paper, &options).unwrap();
        let d = design(a, &options);
        let without_stiffening = design(
            a,
            &PhysicsOptions {
                geometric_stiffening: false,
                ..options.clone()
            },
        );
        for (theta, theta_dot, torque) in [(0.7, 6.0, 3.0), (-1.1, -9.0, -12.0), (2.0, 3.0, 0.5)] {
            let mut delta = vec![0.0; n];
            newton(&mut delta, |x, r| {
                let mut p = plant.clone();
                p.torque = torque;
                let mut y = vec![0.0; 2 * (n + 1)];
                y[0] = theta;
                y[1..=n].copy_from_slice(x);
                y[n + 1] = theta_dot;
                let mut dy = vec![0.0; y.len()];
                p.rhs(&y, &mut dy);
                r.copy_from_slice(&dy[n + 2..]);
            });
            let zero = vec![0.0; n];
            let state = ArmMeasurement {
                theta,
                theta_dot,
                delta: &delta,
                delta_dot: &zero,
            };
            let scale: f64 = (0..n)
                .map(|i| (d.k_pf[i] * d.spring_constants[i] * delta[i]).abs())
                .sum();
            let fast = d.fast_torque(torque, &state).unwrap();
            let mut delta_bar = vec![0.0; n];
            d.quasi_steady_deflection(torque, &state, &mut delta_bar)
                .unwrap();
            let diff: Vec<f64> = delta.iter().zip(&delta_bar).map(|(a, b)| a - b).collect();
            let rel = norm(&diff) / norm(&delta);
            let paper = without_stiffening.fast_torque(torque, &state).unwrap();
            eprintln!(
                "quasi-steady n={n} theta_dot={theta_dot}: |T_f| / scale = {:e}, \
                 |delta_bar - delta*| / |delta*| = {rel:e}; stiffening ignored: {:e}",
                fast.abs() / scale,
                paper.abs() / scale
            );
            assert!(fast.abs() < 1e-9 * scale && rel < 1e-9, "{fast:e} {rel:e}");
            assert!(paper.abs() > 1e-4 * scale);
        }
    }
}

/// Where the quasi-steady deflection does not exist the law says so, with the rule and the state,
/// instead of returning NaN, and so does the gradient. The paper's beam only stiffens as it spins
/// (Mw - Kg has no positive direction), so a beam soft enough to buckle under its payload's
/// weight when held upright (EI = 0.5 < ~0.9 N m2, Euler's pi^2 EI / (4 L^2) against the weight)
/// exercises the rule; hanging down it is stretched and fine.
#[test]
fn a_quasi_steady_deflection_that_does_not_exist_is_reported() {
    let a = [1.42, 4.11];
    let options = PhysicsOptions {
        geometric_stiffening: true,
        g: 9.81,
        ..PhysicsOptions::default()
    };
    let d = design(&a, &options);
    let mut l = [0.0; MAX_MODES * MAX_MODES];
    let spin = d.plant.factor_k_eff(&d.stiffness, 0.0, 1e4, &mut l);
    assert_eq!(spin, Ok(()), "the paper's beam should hold at any hub rate");
    let soft = ArmParams { ei: 0.5, ..arm(&a) };
    let d =
        CompositeDesign::with_options(&ArmMatrices::new(&soft), &ControlParams::paper(), &options)
            .unwrap();
    let mut x = random_inputs(2, 3);
    x[3] = std::f64::consts::FRAC_PI_2;
    let (_, state) = split_inputs(&x, 2);
    let err = d.fast_torque(1.0, &state).unwrap_err();
    let text = err.to_string();
    eprintln!("upright soft beam: {text}");
    assert!(
        text.contains("not positive definite") && text.contains("theta_dot"),
        "{text}"
    );
    let (mut gs, mut gf) = ([0.0; 9], [0.0; 9]);
    assert_eq!(d.torque_gradients(&x, &mut gs, &mut gf), Err(err));
    let mut delta_bar = [0.0; 2];
    assert_eq!(
        d.quasi_steady_deflection(1.0, &state, &mut delta_bar),
        Err(err)
    );
    x[3] = -std::f64::consts::FRAC_PI_2;
    let (_, state) = split_inputs(&x, 2);
    assert!(d.fast_torque(1.0, &state).unwrap().is_finite());
    assert!(d.torque_gradients(&x, &mut gs, &mut gf).is_ok());
}

fn sorted(mut v: Vec<nalgebra::Complex<f64>>) -> Vec<nalgebra::Complex<f64>> {
    v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    v
}

/// The damped boundary layer: eig(A_fast) / epsilon are the eigenvalues of the unscaled
/// delta-system [[0, I], [-H22 K_d, -H22 C]] (built here from the matrices directly), and the
/// LQR designed on it leaves a Hurwitz fast loop.
#[test]
fn damping_enters_the_boundary_layer_with_its_scaling() {
    for a in [&[1.42][..], &[1.42, 4.11][..], &[1.42, 4.11, 7.2, 10.3][..]] {
        let n = a.len();
        let mats = ArmMatrices::new(&arm(a));
        let zeta: Vec<f64> = (0..n).map(|j| 0.05 + 0.1 * j as f64).collect();
        let c = mats.modal_damping(&zeta, true);
        let sp = SingularPerturbation::with_damping(&mats, Some(&c)).unwrap();
        let h = mats.mass.clone().try_inverse().unwrap();
        let h22 = h.view((1, 1), (n, n)).into_owned();
        let kd = DMatrix::from_diagonal(&DVector::from_vec(mats.spring_constants()));
        let mut second = DMatrix::zeros(2 * n, 2 * n);
        second
            .view_mut((0, n), (n, n))
            .copy_from(&DMatrix::identity(n, n));
        second.view_mut((n, 0), (n, n)).copy_from(&(-&h22 * &kd));
        second.view_mut((n, n), (n, n)).copy_from(&(-&h22 * &c));
        let want = sorted(eigenvalues(&second).unwrap());
        let got = sorted(
            eigenvalues(&sp.a_fast)
                .unwrap()
                .into_iter()
                .map(|l| l / sp.epsilon)
                .collect(),
        );
        let worst = got
            .iter()
            .zip(&want)
            .map(|(g, w)| (g - w).norm() / w.norm())
            .fold(0.0, f64::max);
        let options = PhysicsOptions {
            zeta,
            ..PhysicsOptions::default()
        };
        let d = design(a, &options);
        let undamped = design(a, &PhysicsOptions::default());
        let slowest = |d: &CompositeDesign| {
            d.fast_eigenvalues
                .iter()
                .map(|l| l.re)
                .fold(f64::NEG_INFINITY, f64::max)
                / d.epsilon
        };
        eprintln!(
            "damped boundary layer n={n}: eigenvalue relative error {worst:e}; open loop {want:?}; \
             slowest closed-loop fast pole {:.3} (undamped {:.3}) rad/s",
            slowest(&d),
            slowest(&undamped)
        );
        assert!(worst < 1e-10, "{worst:e}");
        assert!(want.iter().all(|l| l.re < 0.0));
        assert!(d.fast_eigenvalues.iter().all(|l| l.re < 0.0));
        assert_ne!(d.k_pf, undamped.k_pf);
    }
}

fn random_inputs(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut uniform = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    (0..5 + 2 * n)
        .map(|i| match i {
            0..=3 => 2.0 * uniform(),
            4 => 8.0 * uniform(),
            i if i < 5 + n => 0.01 * uniform(),
            _ => 0.5 * uniform(),
        })
        .collect()
}

/// With every option on the laws are nonlinear in theta, theta_dot and delta: the analytic
/// gradient against central differences of the laws at random inputs.
#[test]
fn gradients_with_all_options_match_central_differences() {
    for a in [&[1.42][..], &[1.42, 4.11][..], &[1.42, 4.11, 7.2, 10.3][..]] {
        let n = a.len();
        let d = design(a, &all_options(n));
        let len = d.input_len();
        let torques = |x: &[f64]| {
            let (r, s) = split_inputs(x, n);
            let slow = d.computed_torque(r, &s);
            (slow, d.fast_torque(slow, &s).unwrap())
        };
        let mut worst: f64 = 0.0;
        for seed in 0..8 {
            let x = random_inputs(n, seed);
            let (mut slow, mut fast) = (vec![0.0; len], vec![0.0; len]);
            d.torque_gradients(&x, &mut slow, &mut fast).unwrap();
            for i in 0..len {
                let h = 1e-5 * x[i].abs().max(1e-2);
                let (mut xp, mut xm) = (x.clone(), x.clone());
                xp[i] += h;
                xm[i] -= h;
                let ((sp, fp), (sm, fm)) = (torques(&xp), torques(&xm));
                for (got, want, whole) in [
                    (slow[i], (sp - sm) / (2.0 * h), &slow),
                    (fast[i], (fp - fm) / (2.0 * h), &fast),
                ] {
                    let err = (got - want).abs() / norm(whole);
                    worst = worst.max(err);
                    assert!(err < 1e-7, "n={n} seed {seed} input {i}: {got} vs {want}");
                }
            }
        }
        eprintln!("gradients, all options, n={n}: worst error / |gradient| = {worst:e}");
    }
}
