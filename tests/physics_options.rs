//! The physics options (geometric stiffening, modal damping, gravity) and the tip kinematics
//! against independent truth: Southwell's law and an independent shooting solution of the
//! rotating-beam equation, the logarithmic decrement, the textbook static deflection of a
//! cantilever, conservation laws, and finite differences of the tip position along the motion.

use flexarm_fmu::arm::{ArmDynamics, ArmMatrices, ArmParams, ModelVariant, PhysicsOptions};
use flexarm_fmu::control::eig::eigenvalues;
use flexarm_fmu::integrator::{Dopri5, OdeSystem, Tolerance};

/// Roots of 1 + cos a cosh a: the clamped-free beam's eigenvalues.
const CLAMPED_FREE: [f64; 8] = [
    1.875_104_068_711_961,
    4.694_091_132_974_175,
    7.854_757_438_237_613,
    10.995_540_734_875_467,
    14.137_168_391_046_47,
    17.278_759_532_088_237,
    20.420_352_251_041_25,
    23.561_944_901_923_447,
];

const VARIANTS: [ModelVariant; 2] = [ModelVariant::Paper, ModelVariant::Full];

/// Southwell's coefficient of the first mode of a uniform cantilever (hub radius zero).
const K1: f64 = 1.193;

fn advance(sys: &impl OdeSystem, y: &mut [f64], t0: f64, t1: f64, rtol: f64) {
    let mut solver = Dopri5::new(y.len());
    solver
        .advance(sys, y, t0, t1, Tolerance::from_rtol(rtol))
        .unwrap();
}

/// The paper's beam without payload on a hub so heavy it keeps its speed: the rotating cantilever.
fn spinning_beam(n: usize) -> ArmParams {
    ArmParams {
        j_h: 1e9,
        m_payload: 0.0,
        j_payload: 0.0,
        a: CLAMPED_FREE[..n].to_vec(),
        ..ArmParams::paper()
    }
}

fn stiffening(on: bool) -> PhysicsOptions {
    PhysicsOptions {
        geometric_stiffening: on,
        ..PhysicsOptions::default()
    }
}

/// The linearization about the steady spin theta' = omega, delta = 0 (an exact equilibrium):
/// the bending frequencies (positive imaginary parts, ascending) and the positive real
/// eigenvalues (divergence), leaving out the hub's double zero.
fn spin_spectrum(d: &ArmDynamics, omega: f64, scale: f64) -> (Vec<f64>, Vec<f64>) {
    let mut y = vec![0.0; d.state_len()];
    y[d.n + 1] = omega;
    let (a, _) = d.jacobian(&y);
    let lambda = eigenvalues(&a).expect("the QR iteration converges");
    let mut osc: Vec<f64> = lambda
        .iter()
        .filter(|z| z.im > 1e-6 * scale)
        .map(|z| z.im)
        .collect();
    osc.sort_by(f64::total_cmp);
    let real = lambda
        .iter()
        .filter(|z| z.re > 1e-6 * scale && z.im.abs() < 1e-9 * scale)
        .map(|z| z.re)
        .collect();
    (osc, real)
}

/// The first in-plane frequency of the rotating uniform cantilever with a tip mass M_p (no tip
/// inertia), from its own differential equation (not the assumed modes): in xi = x/L, with
/// lambda^2 = rho Omega^2 L^4 / EI, mu = rho omega^2 L^4 / EI and beta = M_p / m, the axial force
/// Omega^2 rho L^2 ((1 - xi^2)/2 + beta) gives
///   W'''' = lambda^2 (((1 - xi^2)/2 + beta) W'' - xi W' + W) + mu W,
/// W(0) = W'(0) = 0, and at the tip (the boundary terms of the energy's variation) W''(1) = 0
/// and W'''(1) - lambda^2 beta W'(1) + (lambda^2 + mu) beta W(1) = 0: the beam's shear, the
/// tip mass's share of the axial force turning with the slope, and the mass's inertia and
/// centrifugal softening. Shooting: RK4 for the two solutions started with W''(0) = 1 and
/// W'''(0) = 1, the first sign change of the tip boundary determinant in mu, then bisection.
/// Returns omega [rad/s].
fn rotating_cantilever_first_frequency(p: &ArmParams, omega_hub: f64) -> f64 {
    let rho = p.m_beam / p.l;
    let unit = (p.ei / (rho * p.l.powi(4))).sqrt();
    let lam2 = (omega_hub / unit).powi(2);
    let beta = p.m_payload / p.m_beam;
    assert_eq!(p.j_payload, 0.0, "the reference has no tip inertia");
    let det = |mu: f64| -> f64 {
        let f = |x: f64, s: [f64; 4]| -> [f64; 4] {
            let w4 = lam2 * ((0.5 * (1.0 - x * x) + beta) * s[2] - x * s[1] + s[0]) + mu * s[0];
            [s[1], s[2], s[3], w4]
        };
        let steps = 2000;
        let h = 1.0 / steps as f64;
        let mut ends = [[0.0; 4]; 2];
        for (k, start) in [[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
            .iter()
            .enumerate()
        {
            let mut s = *start;
            for i in 0..steps {
                let x = i as f64 * h;
                let add = |s: [f64; 4], k: [f64; 4], c: f64| -> [f64; 4] {
                    [
                        s[0] + c * k[0],
                        s[1] + c * k[1],
                        s[2] + c * k[2],
                        s[3] + c * k[3],
                    ]
                };
                let k1 = f(x, s);
                let k2 = f(x + h / 2.0, add(s, k1, h / 2.0));
                let k3 = f(x + h / 2.0, add(s, k2, h / 2.0));
                let k4 = f(x + h, add(s, k3, h));
                for j in 0..4 {
                    s[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
                }
            }
            ends[k] = s;
        }
        let shear = |e: [f64; 4]| e[3] - lam2 * beta * e[1] + (lam2 + mu) * beta * e[0];
        ends[0][2] * shear(ends[1]) - ends[1][2] * shear(ends[0])
    };
    let (mut lo, mut step) = (1e-3, 0.25);
    let first = det(lo);
    let mut hi = lo + step;
    while det(hi).signum() == first.signum() {
        lo = hi;
        hi += step;
        step *= 1.02;
        assert!(hi < 1e4, "no root found");
    }
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if det(mid).signum() == first.signum() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (0.5 * (lo + hi)).sqrt() * unit
}

/// The shooting solver itself against the textbook: at rest the clamped-free beam's first root.
#[test]
fn the_shooting_reference_reproduces_the_clamped_free_root_at_rest() {
    let p = spinning_beam(1);
    let rho = p.m_beam / p.l;
    let unit = (p.ei / (rho * p.l.powi(4))).sqrt();
    let w = rotating_cantilever_first_frequency(&p, 0.0);
    let want = CLAMPED_FREE[0].powi(2) * unit;
    assert!((w / want - 1.0).abs() < 1e-9, "{w} vs {want}");
}

/// One assumed mode is the Rayleigh estimate on the non-rotating shape: Southwell's law
/// omega^2 = omega_0^2 + (K_1 - 1) Omega^2 then holds at every speed, with the K_1 of the
/// tables. Both variants, through the exact linearization at the steady spin.
#[test]
fn one_mode_follows_southwells_law_with_k1_1_193() {
    for variant in VARIANTS {
        let p = spinning_beam(1);
        let d = ArmDynamics::with_options(&p, variant, &stiffening(true)).unwrap();
        let w0 = ArmMatrices::new(&p).clamped_frequencies(true)[0];
        for ratio in [0.25, 0.5, 1.0, 2.0, 3.0] {
            let big_omega = ratio * w0;
            let (osc, real) = spin_spectrum(&d, big_omega, w0);
            assert!(
                real.is_empty(),
                "{variant:?}: stiffened beam diverges at {ratio}"
            );
            let w = osc[0];
            let southwell = (w0 * w0 + (K1 - 1.0) * big_omega * big_omega).sqrt();
            let k1 = 1.0 + (w * w - w0 * w0) / (big_omega * big_omega);
            eprintln!(
                "{variant:?} 1 mode, Omega = {ratio} omega_0: omega/omega_0 = {:.6}, K_1 = {k1:.5}",
                w / w0
            );
            assert!(
                (w / southwell - 1.0).abs() < 5e-3,
                "{variant:?} {ratio}: {w} vs {southwell}"
            );
            assert!((k1 - K1).abs() < 1e-3, "{variant:?} {ratio}: K_1 = {k1}");
        }
    }
}

/// Several modes let the shape adapt to the spin: the first frequency then follows the rotating
/// beam's own equation (the shooting reference) at every speed, and Southwell's law with
/// K_1 = 1.193 as its slow-spin limit (first-order perturbation theory: d omega^2 / d Omega^2 at
/// rest is the Rayleigh quotient on the non-rotating shape).
#[test]
fn several_modes_follow_the_rotating_beam_and_southwell_at_slow_spin() {
    for (n, variant) in [3, 5].into_iter().flat_map(|n| VARIANTS.map(|v| (n, v))) {
        let p = spinning_beam(n);
        let d = ArmDynamics::with_options(&p, variant, &stiffening(true)).unwrap();
        let w0 = ArmMatrices::new(&p).clamped_frequencies(true)[0];
        // The slow-spin slope.
        let small = 0.05 * w0;
        let w = spin_spectrum(&d, small, w0).0[0];
        let k1 = 1.0 + (w * w - w0 * w0) / (small * small);
        eprintln!("{variant:?} {n} modes: slow-spin K_1 = {k1:.5}");
        assert!((k1 - K1).abs() < 1e-3, "{variant:?}: K_1 = {k1}");
        for ratio in [0.5, 1.0, 2.0, 3.0] {
            let big_omega = ratio * w0;
            let (osc, real) = spin_spectrum(&d, big_omega, w0);
            assert!(real.is_empty());
            let w = osc[0];
            let exact = rotating_cantilever_first_frequency(&p, big_omega);
            let southwell = (w0 * w0 + (K1 - 1.0) * big_omega * big_omega).sqrt();
            eprintln!(
                "{variant:?} {n} modes, Omega = {ratio} omega_0: model/exact - 1 = {:+.2e}, \
                 Southwell/exact - 1 = {:+.2e}",
                w / exact - 1.0,
                southwell / exact - 1.0
            );
            // Rayleigh-Ritz: from above; to 0.5 % up to 3 omega_0 with five modes (three modes:
            // up to 2 omega_0, 1 % at 3 omega_0, as the shape departs from the clamped ones).
            assert!(
                w >= exact * (1.0 - 1e-9),
                "{variant:?} {ratio}: {w} below {exact}"
            );
            if n >= 5 || ratio <= 2.0 {
                assert!(
                    w / exact - 1.0 < 5e-3,
                    "{variant:?} {ratio}: {w} vs {exact}"
                );
            }
            // Southwell's law is the slow-spin law: within 0.5 % of the beam up to half the
            // first frequency, several percent off beyond twice it (the mode shape changes).
            if ratio <= 0.5 {
                assert!((southwell / exact - 1.0).abs() < 5e-3);
            }
            if ratio >= 2.0 {
                assert!(southwell / exact - 1.0 > 0.04);
            }
        }
    }
}

/// Without the foreshortening term only the centrifugal softening acts: with no payload
/// Mee = Mw, so every bending frequency obeys omega_j^2 = omega_j0^2 - Omega^2 exactly, and beyond
/// the first clamped frequency the beam diverges with rate sqrt(Omega^2 - omega_0^2).
#[test]
fn without_stiffening_the_spinning_beam_softens_and_buckles() {
    let n = 3;
    for variant in VARIANTS {
        let p = spinning_beam(n);
        let d = ArmDynamics::with_options(&p, variant, &stiffening(false)).unwrap();
        let w0 = ArmMatrices::new(&p).clamped_frequencies(true);
        for ratio in [0.3, 0.6, 0.9] {
            let big_omega = ratio * w0[0];
            let (osc, real) = spin_spectrum(&d, big_omega, w0[0]);
            assert!(real.is_empty() && osc.len() == n);
            for j in 0..n {
                let want = (w0[j] * w0[j] - big_omega * big_omega).sqrt();
                assert!(
                    (osc[j] / want - 1.0).abs() < 1e-7,
                    "{variant:?} mode {j}: {} vs {want}",
                    osc[j]
                );
            }
        }
        let big_omega = 1.5 * w0[0];
        let (osc, real) = spin_spectrum(&d, big_omega, w0[0]);
        let rate = (big_omega * big_omega - w0[0] * w0[0]).sqrt();
        assert_eq!((osc.len(), real.len()), (n - 1, 1), "{variant:?}");
        assert!(
            (real[0] / rate - 1.0).abs() < 1e-7,
            "{variant:?}: {} vs {rate}",
            real[0]
        );
        // The option removes the divergence at that speed.
        let stiff = ArmDynamics::with_options(&p, variant, &stiffening(true)).unwrap();
        assert!(spin_spectrum(&stiff, big_omega, w0[0]).1.is_empty());
    }
}

/// The paper's arm (payload and its inertia: the assumed modes are not orthogonal) on a held hub,
/// three modes, unequal damping ratios.
fn held_arm() -> ArmParams {
    ArmParams {
        j_h: 1e9,
        a: vec![1.42, 4.11, 7.2],
        ..ArmParams::paper()
    }
}

const ZETA: [f64; 3] = [0.02, 0.05, 0.01];

fn damped(zeta: &[f64]) -> PhysicsOptions {
    PhysicsOptions {
        zeta: zeta.to_vec(),
        ..PhysicsOptions::default()
    }
}

/// Released at rest in clamped mode j, the tip vibrates in that mode alone; the logarithmic
/// decrement of successive maxima, delta = ln(x_k / x_{k+1}), gives
/// zeta = delta / sqrt(4 pi^2 + delta^2) exactly for a damped linear oscillator.
#[test]
fn the_logarithmic_decrement_of_each_mode_is_its_damping_ratio() {
    let p = held_arm();
    let mats = ArmMatrices::new(&p);
    let mut worst: f64 = 0.0;
    for variant in VARIANTS {
        let (omega, phi) = mats.clamped_modes(variant == ModelVariant::Paper);
        let d = ArmDynamics::with_options(&p, variant, &damped(&ZETA)).unwrap();
        let n = d.n;
        for j in 0..n {
            let mut y = vec![0.0; d.state_len()];
            // The initial modal state (delta_start): the mode shape, tip about 1 mm.
            let tip: f64 = (0..n).map(|k| d.phi_tip[k] * phi[(k, j)]).sum();
            for k in 0..n {
                y[1 + k] = 1e-3 * phi[(k, j)] / tip;
            }
            let period = 2.0 * std::f64::consts::PI / omega[j];
            let h = period / 400.0;
            let mut samples = vec![d.tip_deflection(&y)];
            let mut solver = Dopri5::new(y.len());
            for i in 0..400 * 6 {
                solver
                    .advance(
                        &d,
                        &mut y,
                        i as f64 * h,
                        (i + 1) as f64 * h,
                        Tolerance::from_rtol(1e-12),
                    )
                    .unwrap();
                samples.push(d.tip_deflection(&y));
            }
            // Maxima, refined by the parabola through the three samples around each.
            let peaks: Vec<f64> = (1..samples.len() - 1)
                .filter(|&i| samples[i] > samples[i - 1] && samples[i] >= samples[i + 1])
                .map(|i| {
                    let (a, b, c) = (samples[i - 1], samples[i], samples[i + 1]);
                    b + (a - c).powi(2) / (8.0 * (2.0 * b - a - c))
                })
                .collect();
            assert!(peaks.len() >= 5, "mode {j}: {} peaks", peaks.len());
            let cycles = (peaks.len() - 1) as f64;
            let dec = (peaks[0] / peaks[peaks.len() - 1]).ln() / cycles;
            let zeta = dec / (4.0 * std::f64::consts::PI.powi(2) + dec * dec).sqrt();
            let e = zeta / ZETA[j] - 1.0;
            worst = worst.max(e.abs());
            eprintln!("{variant:?} mode {}: zeta from the log decrement {zeta:.7} (set {}), rel err {e:+.1e}", j + 1, ZETA[j]);
            assert!(
                e.abs() < 1e-3,
                "{variant:?} mode {j}: {zeta} vs {}",
                ZETA[j]
            );
        }
    }
    eprintln!("log decrement: worst relative error {worst:e}");
}

/// The same through the exact Jacobian at rest: each clamped mode's pair of eigenvalues is
/// -zeta omega +- i omega sqrt(1 - zeta^2).
#[test]
fn jacobian_eigenvalues_of_the_held_arm_carry_the_damping_ratios() {
    let p = held_arm();
    let mats = ArmMatrices::new(&p);
    for variant in VARIANTS {
        let omega = mats.clamped_frequencies(variant == ModelVariant::Paper);
        let d = ArmDynamics::with_options(&p, variant, &damped(&ZETA)).unwrap();
        let (a, _) = d.jacobian(&vec![0.0; d.state_len()]);
        let mut lambda: Vec<_> = eigenvalues(&a)
            .unwrap()
            .into_iter()
            .filter(|z| z.im > 1.0)
            .collect();
        lambda.sort_by(|x, y| x.norm().total_cmp(&y.norm()));
        assert_eq!(lambda.len(), 3);
        for j in 0..3 {
            let (z, w) = (lambda[j], omega[j]);
            assert!(
                (z.norm() / w - 1.0).abs() < 1e-8,
                "{variant:?} {j}: |{z}| vs {w}"
            );
            assert!(
                (-z.re / (ZETA[j] * w) - 1.0).abs() < 1e-6,
                "{variant:?} {j}: {z}"
            );
        }
    }
}

/// The energy, the damping's work and the hub's: integrated alongside the motion of the free
/// (J_h = 2) arm swinging in the vertical plane with every option on, E(t) + W_damping(t) equals
/// E(0) + W_hub(t) (full model), and with no damping E itself is conserved, gravity included.
#[test]
fn energy_balance_with_gravity_stiffening_and_damping() {
    struct WithWork<'a>(&'a ArmDynamics);
    impl OdeSystem for WithWork<'_> {
        fn dim(&self) -> usize {
            self.0.state_len() + 2
        }
        fn rhs(&self, y: &[f64], dy: &mut [f64]) {
            let m = self.0.state_len();
            self.0.rhs(&y[..m], &mut dy[..m]);
            dy[m] = self.0.dissipated_power(&y[..m]);
            dy[m + 1] = self.0.torque * y[self.0.n + 1];
        }
    }
    let p = ArmParams {
        a: vec![1.42, 4.11, 7.2],
        ..ArmParams::paper()
    };
    for zeta in [vec![], vec![0.05, 0.02, 0.01]] {
        let options = PhysicsOptions {
            geometric_stiffening: true,
            zeta: zeta.clone(),
            g: 9.81,
        };
        let mut d = ArmDynamics::with_options(&p, ModelVariant::Full, &options).unwrap();
        let m = d.state_len();
        let mut y = vec![0.0; m + 2];
        // Horizontal, bent (delta_start) and spinning up (theta_dot_start): it falls and swings.
        y[1] = 0.02;
        y[d.n + 1] = 3.0;
        let e0 = d.energy(&y[..m]);
        let scale = options.g * ArmMatrices::new(&p).gravity_theta;
        let mut worst: f64 = 0.0;
        let mut dissipated = 0.0;
        for i in 0..1000 {
            // A torque for the first second, then free.
            d.torque = if i < 100 { 2.0 } else { 0.0 };
            advance(
                &WithWork(&d),
                &mut y,
                i as f64 * 1e-2,
                (i + 1) as f64 * 1e-2,
                1e-11,
            );
            let balance = d.energy(&y[..m]) + y[m] - y[m + 1] - e0;
            worst = worst.max(balance.abs() / scale);
            dissipated = y[m];
        }
        eprintln!("energy balance, zeta = {zeta:?}: worst |E + W_damping - W_hub - E0| / (g mg0) = {worst:e}, W_damping = {dissipated:.4} J");
        assert!(worst < 1e-8, "zeta = {zeta:?}: {worst:e}");
        assert_eq!(zeta.is_empty(), dissipated == 0.0);
        if !zeta.is_empty() {
            assert!(
                dissipated > 1e-3 * scale,
                "the damping must do work here: {dissipated}"
            );
        }
    }
}

/// The held arm in a vertical plane, horizontal, its hub torque balancing the weight (g mg0, an
/// exact equilibrium with the beam bent): with damping on, the tip settles at the Ritz solution
/// K delta = -g G, and that converges with the number of clamped-free modes to the textbook
/// cantilever q L^4 / 8 EI + P L^3 / 3 EI under the beam's weight q = m g / L and the payload's
/// P = M_p g.
#[test]
fn gravity_settles_the_held_arm_at_the_static_cantilever_deflection() {
    let g = 9.81;
    let base = ArmParams {
        j_h: 1e9,
        ..ArmParams::paper()
    };
    let (m, mp, l, ei) = (base.m_beam, base.m_payload, base.l, base.ei);
    let textbook = -((m * g / l) * l.powi(4) / (8.0 * ei) + mp * g * l.powi(3) / (3.0 * ei));
    let mut last_err = f64::INFINITY;
    let settle = |a: Vec<f64>, variant: ModelVariant| -> (f64, f64) {
        let p = ArmParams { a, ..base.clone() };
        let n = p.modes();
        let options = PhysicsOptions {
            zeta: vec![0.7; n],
            g,
            ..PhysicsOptions::default()
        };
        let mut d = ArmDynamics::with_options(&p, variant, &options).unwrap();
        let mats = ArmMatrices::new(&p);
        d.torque = g * mats.gravity_theta;
        let mut y = vec![0.0; d.state_len()];
        advance(&d, &mut y, 0.0, 5.0, 1e-10);
        assert!(y[0].abs() < 1e-6, "the hub is held: theta = {}", y[0]);
        // The static Ritz solution, solved directly.
        let k = mats.stiffness_used(variant == ModelVariant::Paper);
        let load = nalgebra::DVector::from_iterator(n, mats.gravity_delta.iter().map(|v| -g * v));
        let delta = k.lu().solve(&load).unwrap();
        let ritz: f64 = (0..n).map(|j| mats.phi_tip[j] * delta[j]).sum();
        (d.tip_deflection(&y), ritz)
    };
    for n in [1, 2, 3, 4, 6, 8] {
        for variant in VARIANTS {
            let (settled, ritz) = settle(CLAMPED_FREE[..n].to_vec(), variant);
            assert!(
                (settled / ritz - 1.0).abs() < 1e-6,
                "n={n}: settled {settled} vs {ritz}"
            );
            let err = settled / textbook - 1.0;
            eprintln!("{variant:?} {n} clamped-free modes: tip {settled:.7} m, textbook {textbook:.7} m, rel {err:+.2e}");
            // From below, and converging.
            assert!(err < 1e-9, "n={n}: {err}");
            if variant == ModelVariant::Full {
                assert!(
                    err.abs() <= last_err.abs() + 1e-12,
                    "n={n}: {err} after {last_err}"
                );
                last_err = err;
            }
        }
    }
    assert!(last_err.abs() < 2e-3, "8 modes: {last_err}");
    let (paper, _) = settle(vec![1.42, 4.11], ModelVariant::Paper);
    eprintln!(
        "the paper's two modes (1.42, 4.11): tip {paper:.7} m, rel {:+.2e}",
        paper / textbook - 1.0
    );
}

/// tip_velocity and tip_acceleration against central differences of tip_position along the
/// simulated motion, projected on e_t = (-sin theta, cos theta): the tip point's velocity and
/// acceleration in the base frame, transverse to the undeformed beam.
#[test]
fn tip_velocity_and_acceleration_are_the_tip_motion_seen_from_the_base() {
    let p = ArmParams {
        a: vec![1.42, 4.11, 7.2],
        ..ArmParams::paper()
    };
    let options = PhysicsOptions {
        geometric_stiffening: true,
        zeta: vec![0.01, 0.01, 0.01],
        g: 9.81,
    };
    for variant in VARIANTS {
        let mut d = ArmDynamics::with_options(&p, variant, &options).unwrap();
        d.torque = 4.0;
        let mut y = vec![0.0; d.state_len()];
        let h = 2e-4;
        let mut t = 0.0;
        let (mut worst_v, mut worst_a): (f64, f64) = (0.0, 0.0);
        for _ in 0..8 {
            advance(&d, &mut y, t, t + 0.1, 1e-12);
            t += 0.1;
            // y(t + k h) for k = -2..2: forward with the field, backward with the reversed one.
            struct Reversed<'a>(&'a ArmDynamics);
            impl OdeSystem for Reversed<'_> {
                fn dim(&self) -> usize {
                    self.0.state_len()
                }
                fn rhs(&self, y: &[f64], dy: &mut [f64]) {
                    self.0.rhs(y, dy);
                    dy.iter_mut().for_each(|v| *v = -*v);
                }
            }
            let at = |k: i32| -> (f64, f64) {
                let mut yk = y.clone();
                let span = h * k.abs() as f64;
                if k > 0 {
                    advance(&d, &mut yk, 0.0, span, 1e-13);
                } else if k < 0 {
                    advance(&Reversed(&d), &mut yk, 0.0, span, 1e-13);
                }
                d.tip_position(&yk)
            };
            let pos: Vec<(f64, f64)> = (-2..=2).map(at).collect();
            let (sn, cs) = y[0].sin_cos();
            let along = |v: (f64, f64)| -v.0 * sn + v.1 * cs;
            let radial_of = |v: (f64, f64)| v.0 * cs + v.1 * sn;
            let diff1 = |k: usize| ((pos[2 + k].0 - pos[2 - k].0), (pos[2 + k].1 - pos[2 - k].1));
            let diff2 = |k: usize| {
                (
                    pos[2 + k].0 - 2.0 * pos[2].0 + pos[2 - k].0,
                    pos[2 + k].1 - 2.0 * pos[2].1 + pos[2 - k].1,
                )
            };
            // Central differences with one Richardson step: O(h^4).
            let v = (4.0 * along(diff1(1)) / (2.0 * h) - along(diff1(2)) / (4.0 * h)) / 3.0;
            let a = (4.0 * along(diff2(1)) / (h * h) - along(diff2(2)) / (4.0 * h * h)) / 3.0;
            let radial =
                (4.0 * radial_of(diff1(1)) / (2.0 * h) - radial_of(diff1(2)) / (4.0 * h)) / 3.0;
            let (gv, ga) = (d.tip_velocity(&y), d.tip_acceleration_now(&y));
            worst_v = worst_v.max((gv - v).abs() / gv.abs().max(1.0));
            worst_a = worst_a.max((ga - a).abs() / ga.abs().max(1.0));
            // The rest of the tip's velocity is radial, -theta' w(L).
            assert!((radial + y[d.n + 1] * d.tip_deflection(&y)).abs() < 1e-7 * gv.abs().max(1.0));
        }
        eprintln!("{variant:?}: tip velocity rel err {worst_v:e}, acceleration {worst_a:e}");
        assert!(
            worst_v < 1e-8 && worst_a < 1e-6,
            "{variant:?}: {worst_v:e} {worst_a:e}"
        );
    }
}

/// The payload's part of the geometric stiffness (its axial force M_p L Omega^2 along the whole
/// beam) and of the centrifugal softening, against the shooting reference with a tip mass: the
/// paper's payload ratio M_p / m = 0.5, six clamped-free modes (their shear-free tip makes the
/// series converge more slowly with a tip mass).
#[test]
fn with_a_tip_mass_the_stiffened_frequency_follows_the_rotating_beam() {
    let p = ArmParams {
        m_payload: 0.1,
        ..spinning_beam(6)
    };
    let d = ArmDynamics::with_options(&p, ModelVariant::Full, &stiffening(true)).unwrap();
    let w0 = rotating_cantilever_first_frequency(&p, 0.0);
    let mut worst: f64 = 0.0;
    for ratio in [0.0, 0.5, 1.0, 2.0, 3.0] {
        let big_omega = ratio * w0;
        let w = spin_spectrum(&d, big_omega, w0).0[0];
        let exact = rotating_cantilever_first_frequency(&p, big_omega);
        let e = w / exact - 1.0;
        worst = worst.max(e.abs());
        eprintln!("tip mass, Omega = {ratio} omega_0: model/exact - 1 = {e:+.2e}");
        assert!(
            w >= exact * (1.0 - 1e-9) && e < 5e-3,
            "{ratio}: {w} vs {exact}"
        );
    }
    // Without the term the model misses it badly at speed: the payload's stiffening matters.
    let soft = ArmDynamics::with_options(&p, ModelVariant::Full, &stiffening(false)).unwrap();
    let (osc, real) = spin_spectrum(&soft, 0.9 * w0, w0);
    let exact = rotating_cantilever_first_frequency(&p, 0.9 * w0);
    assert!(!real.is_empty() || osc[0] < 0.7 * exact);
    eprintln!("tip mass: worst {worst:e}");
}

/// The test on the simulated motion itself (not the linearization): the hub spinning at
/// Omega = 2 omega_0, the beam released bent in its first clamped shape, the period from the
/// zero crossings of the tip deflection over ten cycles; the frequency is the rotating beam's
/// (the shooting reference) with stiffening, and without it the beam leaves the small-deflection
/// range (it buckles) instead of vibrating.
#[test]
fn simulated_vibration_of_the_spinning_beam_has_the_stiffened_frequency() {
    let n = 5;
    let p = spinning_beam(n);
    let w0 = ArmMatrices::new(&p).clamped_frequencies(true)[0];
    let big_omega = 2.0 * w0;
    let exact = rotating_cantilever_first_frequency(&p, big_omega);
    // The first mode of the spinning beam, by inverse iteration on
    // (K + Omega^2 (Kg - Mw)) x = w^2 Mee x, so the release excites it alone.
    let mats = ArmMatrices::new(&p);
    let a = &mats.stiffness + (&mats.geometric - &mats.mw) * big_omega.powi(2);
    let lu = a.lu();
    let mut shape = nalgebra::DVector::from_element(n, 1.0);
    for _ in 0..60 {
        shape = lu.solve(&(mats.mass_ee() * &shape)).unwrap();
        shape /= shape.norm();
    }
    let tip: f64 = (0..n).map(|j| mats.phi_tip[j] * shape[j]).sum();
    for variant in VARIANTS {
        let d = ArmDynamics::with_options(&p, variant, &stiffening(true)).unwrap();
        let mut y = vec![0.0; d.state_len()];
        for j in 0..n {
            // delta_start: a 0.1 mm tip deflection in that shape.
            y[1 + j] = 1e-4 * shape[j] / tip;
        }
        y[n + 1] = big_omega;
        let period_guess = 2.0 * std::f64::consts::PI / exact;
        let h = period_guess / 200.0;
        let mut crossings = Vec::new();
        let mut prev = d.tip_deflection(&y);
        let mut solver = Dopri5::new(y.len());
        let mut i = 0;
        while crossings.len() < 21 {
            // Twice the time ten periods take: a frequency far off fails here, not by hanging.
            assert!(
                i < 4000,
                "{variant:?}: {} crossings in 20 periods' time",
                crossings.len()
            );
            let (t0, t1) = (i as f64 * h, (i + 1) as f64 * h);
            solver
                .advance(&d, &mut y, t0, t1, Tolerance::from_rtol(1e-12))
                .unwrap();
            let now = d.tip_deflection(&y);
            if prev > 0.0 && now <= 0.0 || prev < 0.0 && now >= 0.0 {
                crossings.push(t0 + h * prev / (prev - now));
            }
            prev = now;
            i += 1;
        }
        // Ten periods between the 1st and the 21st crossing.
        let w = 2.0 * std::f64::consts::PI * 10.0 / (crossings[20] - crossings[0]);
        eprintln!(
            "{variant:?} simulated at Omega = 2 omega_0: omega = {w:.4} rad/s, \
             rotating beam {exact:.4}, rel {:+.1e}",
            w / exact - 1.0
        );
        assert!(
            (w / exact - 1.0).abs() < 5e-3,
            "{variant:?}: {w} vs {exact}"
        );
        // And the motion is the linearization's: the Jacobian at the steady spin is exact.
        let lin = spin_spectrum(&d, big_omega, w0).0[0];
        assert!((w / lin - 1.0).abs() < 1e-5, "{variant:?}: {w} vs {lin}");
        // Without the term: the same start diverges past 1 % of the length within a second.
        let soft = ArmDynamics::with_options(&p, variant, &stiffening(false)).unwrap();
        let mut y = vec![0.0; soft.state_len()];
        y[1] = 1e-4;
        y[n + 1] = big_omega;
        let mut solver = Dopri5::new(y.len());
        let mut t = 0.0;
        while soft.tip_deflection(&y).abs() < 0.01 * p.l {
            solver
                .advance(&soft, &mut y, t, t + 0.01, Tolerance::from_rtol(1e-10))
                .unwrap();
            t += 0.01;
            assert!(t < 1.0, "{variant:?}: no divergence");
        }
    }
}

/// The critical g of the held arm pointing straight up (theta = pi/2, delta = 0: an equilibrium),
/// where the weight's axial compression (the stiffening option's gravity part) makes the first
/// bending mode diverge: by bisection on the exact Jacobian's spectrum (fewer than n bending
/// pairs left).
fn critical_g(p: &ArmParams, variant: ModelVariant) -> f64 {
    let n = p.modes();
    let buckled = |g: f64| -> bool {
        let options = PhysicsOptions {
            geometric_stiffening: true,
            g,
            ..PhysicsOptions::default()
        };
        let d = ArmDynamics::with_options(p, variant, &options).unwrap();
        let mut y = vec![0.0; d.state_len()];
        y[0] = std::f64::consts::FRAC_PI_2;
        let (a, _) = d.jacobian(&y);
        // The hub's pair is real (an inverted pendulum on a huge inertia), the beam's imaginary.
        let bending = eigenvalues(&a)
            .unwrap()
            .iter()
            .filter(|z| z.im > 1e-2)
            .count();
        bending < n
    };
    let (mut lo, mut hi) = (1.0, 1e5);
    assert!(!buckled(lo) && buckled(hi));
    while hi / lo - 1.0 > 1e-9 {
        let mid = (lo * hi).sqrt();
        if buckled(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// The standing column: it buckles under its own weight at Greenhill's q_cr L^3 / EI = 7.837
/// (q = m g / L), and under a tip weight on a (nearly) massless beam at Euler's
/// P_cr = pi^2 EI / (4 L^2) (P = M_p g). Rayleigh-Ritz finds both from above; the clamped-free
/// modes carry no tip shear, so the tip load converges more slowly (8 modes: 1.2e-4, of which
/// the 1e-6 kg beam's own weight is ~3e-6).
#[test]
fn the_standing_arm_buckles_at_greenhills_and_eulers_loads() {
    for variant in VARIANTS {
        // The hub held by its inertia: near buckling the bending frequency goes to zero and the
        // weight's moment couples it to the hub (G g theta), negligible only while
        // omega^2 J_h >> (g G)^2 / K; J_h = 1e15 keeps that down to the 1e-2 rad/s threshold of
        // `critical_g` (1e9 shifts the load by 1.5e-3).
        let own = ArmParams {
            j_h: 1e15,
            m_payload: 0.0,
            j_payload: 0.0,
            a: CLAMPED_FREE.to_vec(),
            ..ArmParams::paper()
        };
        // (3/2 j)^2 with j = 1.86635, the first zero of J_{-1/3} (Timoshenko & Gere 2.9).
        let greenhill = 7.83735 * own.ei / (own.m_beam * own.l * own.l);
        let g = critical_g(&own, variant);
        eprintln!(
            "{variant:?} own weight: g_cr = {g:.2} m/s2, Greenhill {greenhill:.2}, rel {:+.1e}",
            g / greenhill - 1.0
        );
        assert!(
            g / greenhill - 1.0 > -1e-6 && g / greenhill - 1.0 < 2e-5,
            "{g} vs {greenhill}"
        );
        for n in [4, 8] {
            let tip = ArmParams {
                m_beam: 1e-6,
                m_payload: 0.1,
                a: CLAMPED_FREE[..n].to_vec(),
                ..own.clone()
            };
            let euler =
                std::f64::consts::PI.powi(2) * tip.ei / (4.0 * tip.l * tip.l * tip.m_payload);
            let g = critical_g(&tip, variant);
            eprintln!("{variant:?} tip weight, {n} modes: g_cr = {g:.2} m/s2, Euler {euler:.2}, rel {:+.1e}", g / euler - 1.0);
            assert!(
                g / euler - 1.0 > -1e-6 && g / euler - 1.0 < if n == 8 { 3e-4 } else { 2e-3 },
                "{g} vs {euler}"
            );
        }
    }
}
