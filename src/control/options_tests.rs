//! The laws with the plant options against independent truths: the plant's own equations
//! (static balances by Newton on `ArmDynamics::rhs`, closed-loop simulation with the project's
//! integrator), a second eigenvalue computation, central differences, and bits recorded before
//! the options existed.

use super::*;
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

/// The inputs of the golden record (the reference, the hub state, deflections of 1 cm scale).
fn golden_inputs(n: usize, k: usize) -> Vec<f64> {
    (0..5 + 2 * n)
        .map(|i| {
            let scale = if (5..5 + n).contains(&i) { 0.01 } else { 1.0 };
            ((i as f64 + 1.0) * (0.37 + k as f64 * 0.91)).sin() * scale
        })
        .collect()
}

/// Gains, zeta_bar gain, fast eigenvalues, epsilon, (slow, fast, composite) at four inputs and
/// the gradients, recorded from `new` at 7fa3de2, before the options: `new` and `with_options`
/// with default (or explicitly zero) options must reproduce every bit.
#[test]
fn default_options_reproduce_the_papers_design_bit_for_bit() {
    let golden: [(usize, f64, &[u64]); 6] = [
        (
            1,
            2.0,
            &[
                0xbfd91aecbf52b461,
                0xc006a1787fc23d60,
                0xbfc12d64117b4469,
                0xbfe1bbd9388d8271,
                0x3ffa9c6e4484e500,
                0xbfe1bbd9388d8271,
                0xbffa9c6e4484e500,
                0x3faf4d2c00157312,
                0xc039e14c2390e6b3,
                0x4037b8d5c3972fa1,
                0xc00143b2ffcdb890,
                0x40526597011359f8,
                0x4039a5c1577d1bbc,
                0x4058cf0756f2a0e7,
                0x40215a70a166ca20,
                0x40321a11d5c7c550,
                0x403ac74a267b2a60,
                0x400421e2e94d0fbe,
                0x402a4fb12f61459f,
                0x402f5829e9b4898e,
                0x4041ed916872b021,
                0x4031ed916872b021,
                0x4001ed916872b021,
                0xc041ed916872b021,
                0xc031ed916872b021,
                0x0000000000000000,
                0x0000000000000000,
                0x3ffe3342378208ff,
                0x3fee3342378208ff,
                0x3fbe3342378208ff,
                0xbffe3342378208ff,
                0xbfee3342378208ff,
                0x405a3cfb68eda681,
                0x404722c32374bfae,
            ],
        ),
        (
            1,
            0.0,
            &[
                0xbffc6a005eda6f4b,
                0xc003a192db9a1d41,
                0xbff3f7485d15410b,
                0xbff0d92583415300,
                0x0000000000000000,
                0xc079295723d8073f,
                0x0000000000000000,
                0x3faf4d2c00157312,
                0xc00643f18a526561,
                0x4032a6c6b6585e3b,
                0x402fbc910a1c231e,
                0x401fa79ad8622ebd,
                0x40441aa0160c1ced,
                0x40480f93711862c5,
                0x3feddbee3c7159f4,
                0x403375652b2b592e,
                0x403464449d0ee3fe,
                0x3fd1520b4cffed8e,
                0x4025e570bfed9db2,
                0x402670011a559d1e,
                0x400ed916872b020c,
                0x3ffed916872b020c,
                0x3fced916872b020c,
                0xc00ed916872b020c,
                0xbffed916872b020c,
                0x0000000000000000,
                0x0000000000000000,
                0x4021171fc2cd6a2c,
                0x4011171fc2cd6a2c,
                0x3fe1171fc2cd6a2c,
                0xc021171fc2cd6a2c,
                0xc011171fc2cd6a2c,
                0x407db249e3bc00b1,
                0x404411ba6e03b6f6,
            ],
        ),
        (
            2,
            2.0,
            &[
                0xbfc6aef159f9a99b,
                0xc006cf7514da741f,
                0xc00782f69a660dc1,
                0xc0038c86ca9cd98e,
                0xbfc12d64117b4469,
                0xbf84f173b3c9e009,
                0xbfe1ae9adf5bf46d,
                0x3ffa99fd1e6dbfa3,
                0xbfe1ae9adf5bf46d,
                0xbffa99fd1e6dbfa3,
                0xc00885fd1fdaf0db,
                0x40288f2a9ea339f3,
                0xc00885fd1fdaf0db,
                0xc0288f2a9ea339f3,
                0x3faf4d2c00157312,
                0xc039e14c2390e6b3,
                0xc05ee808123f1169,
                0xc062b02d8d91a58b,
                0x40526597011359f8,
                0xc092d13fa629faa4,
                0xc091aae63618c504,
                0x40215a70a166ca20,
                0x4092c2c7fa75bf0e,
                0x4092e57cdbb88ca2,
                0x400421e2e94d0fbe,
                0x4083474240fcba4f,
                0x40835b6423e6075f,
                0x4041ed916872b021,
                0x4031ed916872b021,
                0x4001ed916872b021,
                0xc041ed916872b021,
                0xc031ed916872b021,
                0x0000000000000000,
                0x0000000000000000,
                0x0000000000000000,
                0x0000000000000000,
                0x3ffe5f0608ec7847,
                0x3fee5f0608ec7847,
                0x3fbe5f0608ec7847,
                0xbffe5f0608ec7847,
                0xbfee5f0608ec7847,
                0x4047b504eff162ab,
                0x40dc0b33884cda8b,
                0x4048094980b8ea9c,
                0x40978266c28a1568,
            ],
        ),
        (
            2,
            0.0,
            &[
                0xbfdc38a3661ce666,
                0xc0319b541690b999,
                0xc0078b08fa6ce666,
                0xc0001d3f32aab600,
                0xbff3f7485d154106,
                0xbfb857da89246a42,
                0xc008be5218b48bd0,
                0x400f611196fb031e,
                0xc008be5218b48bd0,
                0xc00f611196fb031e,
                0xbff0d61ce03b9299,
                0x0000000000000000,
                0xc0d2612e30b0998f,
                0x0000000000000000,
                0x3faf4d2c00157312,
                0xc00643f18a526561,
                0x4085e3585913fa4f,
                0x4085cd146789a7ea,
                0x401fa79ad8622ebd,
                0xc0727066602c63f3,
                0xc071f1c7f4cadb38,
                0x3feddbee3c7159f4,
                0x40983a829b76c869,
                0x40983e3e193e5694,
                0x3fd1520b4cffed8e,
                0x408d98d9cba83fd9,
                0x408d9b040d11dfd7,
                0x400ed916872b020c,
                0x3ffed916872b020c,
                0x3fced916872b020c,
                0xc00ed916872b020c,
                0xbffed916872b020c,
                0x0000000000000000,
                0x0000000000000000,
                0x0000000000000000,
                0x0000000000000000,
                0x402127c1349c3dd6,
                0x401127c1349c3dd6,
                0x3fe127c1349c3dd6,
                0xc02127c1349c3dd6,
                0xc01127c1349c3dd6,
                0x405d7eb297688bd1,
                0x4105a57155e54cd8,
                0x40481189fe24a3d9,
                0x409360fcb276fd13,
            ],
        ),
        (
            3,
            2.0,
            &[
                0x3ff525ef1a22779f,
                0xbff274df8a348286,
                0xc035b4098717f135,
                0xc006ac50669c220f,
                0xc00917e5e16360c9,
                0xc002465d98969696,
                0xbfc12d64117b4469,
                0xbf84f173b3c9e006,
                0xbf84a5d1b63028ca,
                0xc007f80f6042ca8c,
                0x40284a95108905b3,
                0xc007f80f6042ca8c,
                0xc0284a95108905b3,
                0xbfe1b796ba6ddd80,
                0x3ffa9a80b0ca99af,
                0xbfe1b796ba6ddd80,
                0xbffa9a80b0ca99af,
                0xc022e392603dd2b6,
                0x40415bd582354124,
                0xc022e392603dd2b6,
                0xc0415bd582354124,
                0x3faf4d2c00157312,
                0xc039e14c2390e6b3,
                0xc0beb5bb9436a639,
                0xc0becf9ce05a3720,
                0x40526597011359f8,
                0xc0944c6a05329a33,
                0xc093261095216494,
                0x40215a70a166ca20,
                0xc0de70bebf5267a6,
                0xc0de6e93713e3acd,
                0x400421e2e94d0fbe,
                0xc0990623db5f9100,
                0xc098fc12e9eaea78,
                0x4041ed916872b021,
                0x4031ed916872b021,
                0x4001ed916872b021,
                0xc041ed916872b021,
                0xc031ed916872b021,
                0x0000000000000000,
                0x0000000000000000,
                0x0000000000000000,
                0x0000000000000000,
                0x0000000000000000,
                0x0000000000000000,
                0x3ffe898cf1f2ed9d,
                0x3fee898cf1f2ed9d,
                0x3fbe898cf1f2ed9d,
                0xbffe898cf1f2ed9d,
                0xbfee898cf1f2ed9d,
                0xc0761a45fd01735e,
                0x40c6b0e60d001b3c,
                0x413f67256cec033a,
                0x40472dd8fd4b1868,
                0x409e2d5356238ebe,
                0x40c9dd749026b543,
            ],
        ),
        (
            3,
            0.0,
            &[
                0x40118ff449fa4ccc,
                0xc0294a1235dbe666,
                0xc0515b9f8783dfff,
                0xc0074fc9bedf4ccc,
                0xc007017e33168ccc,
                0xbff64ce0c7baffff,
                0xbff3f7485d1540ef,
                0xbfb857da8924726d,
                0xbfb7fff13bff681e,
                0xc008a7fd7a8a642d,
                0x400f486793cbdecc,
                0xc008a7fd7a8a642d,
                0xc00f486793cbdecc,
                0xbff0d4c55ce2b255,
                0x0000000000000000,
                0xc02516d36d226152,
                0x40317c5b354d1470,
                0xc02516d36d226152,
                0xc0317c5b354d1470,
                0xc1084939f5a46bdd,
                0x0000000000000000,
                0x3faf4d2c00157312,
                0xc00643f18a526561,
                0x40b40596a6389322,
                0x40b402ce280748d5,
                0x401fa79ad8622ebd,
                0xc0e2ffc80f75c6e4,
                0xc0e2fecad29f03d3,
                0x3feddbee3c7159f4,
                0xc0f1268b0c0bfefc,
                0xc0f1267c1e14e0c3,
                0x3fd1520b4cffed8e,
                0xc0d1d6444cc741b5,
                0xc0d1d632fabbf4b5,
                0x400ed916872b020c,
                0x3ffed916872b020c,
                0x3fced916872b020c,
                0xc00ed916872b020c,
                0xbffed916872b020c,
                0x0000000000000000,
                0x0000000000000000,
                0x0000000000000000,
                0x0000000000000000,
                0x0000000000000000,
                0x0000000000000000,
                0x402137e0bef29559,
                0x401137e0bef29559,
                0x3fe137e0bef29559,
                0xc02137e0bef29559,
                0xc01137e0bef29559,
                0xc0925add20729d48,
                0x40ff176a0aa8a3c2,
                0x41591d923269c56e,
                0x4047d4f846c5d4a4,
                0x409baaa792b27559,
                0x40bf8ff9ce8c7039,
            ],
        ),
    ];
    let a = [1.42, 4.11, 7.2];
    for (n, j_h, bits) in golden {
        let p = ArmParams {
            a: a[..n].to_vec(),
            j_h,
            ..ArmParams::paper()
        };
        let mats = ArmMatrices::new(&p);
        let zero_zeta = PhysicsOptions {
            zeta: vec![0.0; n],
            ..PhysicsOptions::default()
        };
        let designs = [
            CompositeDesign::new(&mats, &ControlParams::paper()).unwrap(),
            CompositeDesign::with_options(&mats, &ControlParams::paper(), &zero_zeta).unwrap(),
        ];
        for d in designs {
            let mut got = vec![];
            for v in d.k_pf.iter().chain(&d.k_vf).chain(&d.zeta_bar_gain) {
                got.push(v.to_bits());
            }
            for l in &d.fast_eigenvalues {
                got.push(l.re.to_bits());
                got.push(l.im.to_bits());
            }
            got.push(d.epsilon.to_bits());
            for k in 0..4 {
                let x = golden_inputs(n, k);
                let (r, s) = split_inputs(&x, n);
                let slow = d.computed_torque(r, &s);
                let fast = d.fast_torque(slow, &s).unwrap();
                got.extend([slow, fast, d.composite(r, &s).unwrap()].map(f64::to_bits));
            }
            let (mut gs, mut gf) = (vec![0.0; 5 + 2 * n], vec![0.0; 5 + 2 * n]);
            d.torque_gradients(&golden_inputs(n, 1), &mut gs, &mut gf)
                .unwrap();
            got.extend(gs.iter().chain(&gf).map(|v| v.to_bits()));
            assert_eq!(got, bits, "n = {n}, J_h = {j_h}");
        }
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
    let spin = d.plant.factor_k_eff(&d.spring_constants, 0.0, 1e4, &mut l);
    assert_eq!(spin, Ok(()), "the paper's beam should hold at any hub rate");
    let soft = ArmParams { ei: 0.5, ..arm(&a) };
    let d =
        CompositeDesign::with_options(&ArmMatrices::new(&soft), &ControlParams::paper(), &options)
            .unwrap();
    let mut x = golden_inputs(2, 0);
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
