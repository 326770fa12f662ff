//! `hub_clamped`: the hub held at theta_start with theta_dot = 0, the beam vibrating on a clamped
//! root. Checked against Euler-Bernoulli beam theory: the static tip deflection of a cantilever
//! under its own weight and a tip mass, the clamp's torque (the weight's moment about the hub),
//! and the exact clamped frequencies (`arm::frequency`); the Jacobian against central differences.

use flexarm_fmu::arm::frequency::exact_clamped_frequencies;
use flexarm_fmu::arm::ArmParams;
use flexarm_fmu::interface::flexible_arm::vr;
use flexarm_fmu::interface::{Interface, FLEXIBLE_ARM_MODES};
use flexarm_fmu::test_kit::fmi2::*;
use flexarm_fmu::test_kit::vrs::vr_of;

/// A clamped plant of `n` modes, payload mode shapes, the given Real parameters set.
fn clamped(n: usize, me: bool, reals: &[(&str, f64)]) -> (Fmu, &'static Interface) {
    let interface = FLEXIBLE_ARM_MODES[n - 1];
    let fmu = match me {
        true => Fmu::instantiate_me(interface.guid),
        false => Fmu::instantiate(interface.guid),
    }
    .unwrap();
    assert_eq!(fmi2SetBoolean(fmu.c, &vr::HUB_CLAMPED, 1, &1), OK);
    assert_eq!(fmu.set_integer(vr::MODE_SHAPES, 2), OK);
    for &(name, v) in reals {
        assert_eq!(fmu.set_real(vr_of(interface, name), v), OK, "{name}");
    }
    (fmu, interface)
}

/// The paper's arm: a cantilever of weight q = m g / L per length and a tip weight P = M_p g
/// bends to w(L) = -(q L^4 / 8 EI + P L^3 / 3 EI) (Euler-Bernoulli); the clamp holds the
/// weight's moment g (m L / 2 + M_p L) less the input torque; theta and theta_dot never move.
#[test]
fn the_clamped_beam_bends_under_gravity_as_a_cantilever() {
    let (m, mp, l, ei, g) = (0.2, 0.1, 1.2f64, 60.0, 9.81);
    let textbook = -(m * g / l * l.powi(4) / (8.0 * ei) + mp * g * l.powi(3) / (3.0 * ei));
    let moment = g * (m * l / 2.0 + mp * l);
    let mut errors = Vec::new();
    for n in [2, 4, 8] {
        let mut reals = vec![("g", g), ("theta_dot_start", 3.0)];
        let zetas: Vec<String> = (1..=n).map(|j| format!("zeta[{j}]")).collect();
        reals.extend(zetas.iter().map(|z| (z.as_str(), 0.7)));
        let (fmu, _) = clamped(n, false, &reals);
        fmu.initialize();
        let torque = 3.0;
        for k in 0..400 {
            assert_eq!(fmu.set_real(vr::TORQUE, torque), OK);
            assert_eq!(fmu.step(k as f64 * 1e-2, 1e-2), OK, "{:?}", fmu.messages());
        }
        // The hub is held: at theta_start, at rest (theta_dot_start is overridden), exactly.
        assert_eq!(fmu.reals(&[vr::THETA, vr::THETA_DOT]), [0.0, 0.0]);
        let w = fmu.get_real(vr::TIP_DEFLECTION);
        let e = w / textbook - 1.0;
        eprintln!("N = {n}: w(L) = {w:.6e} m, Euler-Bernoulli {textbook:.6e} m, rel {e:+.1e}");
        errors.push(e.abs());
        let reaction = fmu.get_real(vr::HUB_REACTION_TORQUE);
        // At rest the hub row is the moment balance alone: exact whatever N.
        assert!(
            (reaction - (moment - torque)).abs() < 1e-9 * moment,
            "N = {n}: {reaction} vs {}",
            moment - torque
        );
        let acceleration = fmu.get_real(vr::TIP_ACCELERATION);
        assert!(acceleration.abs() < 1e-6 * g, "{acceleration}");
    }
    // Assumed modes converge to the beam from above in stiffness, so from below in deflection.
    assert!(errors[2] < 1e-3 && errors[2] < errors[0], "{errors:?}");
}

/// Released bent, with the higher modes damped out and the first undamped, the tip vibrates at
/// the FMU's omega_clamped[1], which is the exact first clamped frequency of the beam with its
/// tip mass and tip inertia (Euler-Bernoulli) to the assumed modes' accuracy; the Model Exchange
/// Jacobian's eigenvalues have |lambda| = omega_clamped[j] for every j, and approach the exact ones from
/// above.
#[test]
fn the_clamped_beam_vibrates_at_the_exact_clamped_frequencies() {
    let n = 8;
    let zetas: Vec<String> = (2..=n).map(|j| format!("zeta[{j}]")).collect();
    let mut reals = vec![("J_h", 0.0), ("J_payload", 0.002), ("delta_start[1]", 1e-3)];
    reals.extend(zetas.iter().map(|z| (z.as_str(), 0.3)));
    let (fmu, interface) = clamped(n, false, &reals);
    fmu.initialize();
    let omega_fmu: Vec<f64> = (1..=n)
        .map(|j| fmu.get_real(vr_of(interface, &format!("omega_clamped[{j}]"))))
        .collect();
    let params = ArmParams {
        j_h: 0.0,
        j_payload: 0.002,
        a: vec![0.0; n],
        ..ArmParams::paper()
    };
    let exact = exact_clamped_frequencies(&params, n);
    let model_error = omega_fmu[0] / exact[0] - 1.0;
    eprintln!(
        "N = {n}: omega_clamped[1] = {:.7}, exact {:.7}, rel {model_error:+.1e}",
        omega_fmu[0], exact[0]
    );
    assert!(
        (0.0..1e-5).contains(&model_error),
        "{omega_fmu:?} vs {exact:?}"
    );
    let period = 2.0 * std::f64::consts::PI / exact[0];
    let h = period / 100.0;
    let (mut crossings, mut prev) = (Vec::new(), fmu.get_real(vr::TIP_DEFLECTION));
    let mut k = 0;
    while crossings.len() < 41 {
        assert!(
            k < 10_000,
            "no 20 periods in 100 periods' time: {crossings:?}"
        );
        assert_eq!(fmu.step(k as f64 * h, h), OK, "{:?}", fmu.messages());
        let now = fmu.get_real(vr::TIP_DEFLECTION);
        // After ten periods, when the damped modes have died out.
        if (prev > 0.0) != (now > 0.0) && k as f64 * h > 10.0 * period {
            crossings.push(k as f64 * h + h * prev / (prev - now));
        }
        prev = now;
        k += 1;
    }
    let omega = 2.0 * std::f64::consts::PI * 20.0 / (crossings[40] - crossings[0]);
    let e = omega / omega_fmu[0] - 1.0;
    eprintln!(
        "simulated {omega:.7} rad/s, omega_clamped[1] {:.7}, rel {e:+.1e}",
        omega_fmu[0]
    );
    assert!(e.abs() < 1e-6, "{omega} vs {}", omega_fmu[0]);

    let (fmu, _) = clamped(n, true, &reals);
    fmu.start_continuous_time();
    let (states, ders) = (interface.states, interface.derivatives);
    let nx = states.len();
    let mut a = nalgebra::DMatrix::zeros(nx, nx);
    for k in 0..nx {
        let col = fmu.directional(ders, &[states[k]], &[1.0]);
        for i in 0..nx {
            a[(i, k)] = col[i];
        }
    }
    let lambda = flexarm_fmu::control::eig::eigenvalues(&a).unwrap();
    // |lambda| = omega, damped or not.
    let mut oscillating: Vec<f64> = lambda
        .iter()
        .filter(|z| z.im > 1.0)
        .map(|z| z.norm())
        .collect();
    oscillating.sort_by(f64::total_cmp);
    assert_eq!(oscillating.len(), n, "{lambda:?}");
    for (got, want) in oscillating.iter().zip(&omega_fmu) {
        assert!(
            (got / want - 1.0).abs() < 1e-9,
            "{oscillating:?} vs {omega_fmu:?}"
        );
    }
    // The higher exact frequencies are approached from above (Rayleigh-Ritz).
    for j in 1..n {
        assert!(
            omega_fmu[j] >= exact[j] * (1.0 - 1e-9),
            "{omega_fmu:?} vs {exact:?}"
        );
    }
}

/// The clamped equations are affine in the state and the torque: the exact directional
/// derivatives equal central differences to round-off, for the state derivatives, the tip's
/// acceleration and the reaction torque, with gravity, damping and stiffening on and the hub held
/// off the horizontal.
#[test]
fn the_clamped_jacobian_is_exact() {
    let n = 2;
    let reals = [
        ("g", 9.81),
        ("zeta[1]", 0.05),
        ("zeta[2]", 0.02),
        ("theta_start", 0.4),
    ];
    let (fmu, interface) = clamped(n, true, &reals);
    assert_eq!(fmi2SetBoolean(fmu.c, &vr::GEOMETRIC_STIFFENING, 1, &1), OK);
    fmu.start_continuous_time();
    let x = [0.4, 0.01, -0.002, 0.0, 0.3, -0.1];
    assert_eq!(fmu.set_states(&x), OK);
    assert_eq!(fmu.set_real(vr::TORQUE, 2.0), OK);
    let mut unknowns: Vec<u32> = interface.derivatives.to_vec();
    unknowns.extend([vr::TIP_ACCELERATION, vr::HUB_REACTION_TORQUE]);
    let knowns: Vec<u32> = interface
        .states
        .iter()
        .copied()
        .chain([vr::TORQUE])
        .collect();
    let base: Vec<f64> = x.iter().copied().chain([2.0]).collect();
    let values = |v: &[f64]| {
        assert_eq!(fmu.set_states(&v[..6]), OK);
        assert_eq!(fmu.set_real(vr::TORQUE, v[6]), OK);
        fmu.reals(&unknowns)
    };
    for (k, &known) in knowns.iter().enumerate() {
        let step = 1e-3;
        let (mut up, mut down) = (base.clone(), base.clone());
        up[k] += step;
        down[k] -= step;
        let (hi, lo) = (values(&up), values(&down));
        values(&base);
        let exact = fmu.directional(&unknowns, &[known], &[1.0]);
        for (i, d) in exact.iter().enumerate() {
            let central = (hi[i] - lo[i]) / (2.0 * step);
            let scale = 1.0 + hi[i].abs().max(lo[i].abs()) / step;
            assert!(
                (d - central).abs() < 1e-9 * scale,
                "d vr {} / d vr {known}: {d} vs {central}",
                unknowns[i]
            );
        }
    }
    // The torque goes into the clamp: the motion does not see it, the reaction does, one to one.
    let d = fmu.directional(&unknowns, &[vr::TORQUE], &[1.0]);
    assert!(d[..6].iter().all(|v| *v == 0.0), "{d:?}");
    assert_eq!(d[7], -1.0);
}
