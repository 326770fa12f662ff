//! The controller designs on the equations the plant integrates, through both FMUs' C API: the
//! frequencies it reports are the plant's for every option, the closed loops of the arm that ran
//! away (payload mode shapes on the full model) and of the one that kept swinging (stiffening
//! under gravity, upright) settle, fmi2ExitInitializationMode refuses a design whose linearized
//! loop is unstable at the target and says why with the numbers, and a seeded family of random
//! arms over every option either passes that check, with the loop assembled independently from
//! the two FMUs' directional derivatives stable (and, for the smaller ones, a simulation that
//! decays), or is refused with a reason.

use flexarm_fmu::arm::frequency::{exact_clamped_frequencies, payload_eigenvalues};
use flexarm_fmu::arm::{ArmDynamics, ArmMatrices, ArmParams, ModelVariant, PhysicsOptions};
use flexarm_fmu::control::closed_loop::{linearize, MARGINAL_SHARE};
use flexarm_fmu::control::composite::{ArmMeasurement, CompositeDesign, ControlParams, Reference};
use flexarm_fmu::control::eig::eigenvalues;
use flexarm_fmu::integrator::{Dopri5, Tolerance};
use flexarm_fmu::interface::{Interface, ARM_CONTROLLER_MODES, FLEXIBLE_ARM_MODES};
use flexarm_fmu::test_kit::fmi2::*;
use flexarm_fmu::test_kit::vrs::{measured, vr_of as vr};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::FRAC_PI_2;

/// One arm with every option both FMUs declare.
#[derive(Debug, Clone)]
struct Arm {
    n: usize,
    l: f64,
    m_beam: f64,
    ei: f64,
    m_payload: f64,
    j_payload: f64,
    j_h: f64,
    model: i32,
    mode_shapes: i32,
    g: f64,
    zeta: f64,
    stiffening: bool,
    /// 1 = computed torque, 2 = composite (controller only).
    law: i32,
    theta_ref: f64,
    k_p: f64,
    k_v: f64,
}

/// The arm of the report: 3 modes, L 0.8, m_beam 0.35, EI 12, m_payload 0.25, J_payload 5e-4,
/// J_h 0.3, the full model, given mode shapes, composite control to pi/2.
fn issue_arm() -> Arm {
    Arm {
        n: 3,
        l: 0.8,
        m_beam: 0.35,
        ei: 12.0,
        m_payload: 0.25,
        j_payload: 5e-4,
        j_h: 0.3,
        model: 2,
        mode_shapes: 1,
        g: 0.0,
        zeta: 0.0,
        stiffening: false,
        law: 2,
        theta_ref: FRAC_PI_2,
        k_p: 16.0,
        k_v: 8.0,
    }
}

fn interfaces(n: usize) -> (&'static Interface, &'static Interface) {
    (FLEXIBLE_ARM_MODES[n - 1], ARM_CONTROLLER_MODES[n - 1])
}

/// Sets the arm's parameters and options on an FMU of either kind (the names both declare, and
/// the law, gains and target on the controller); every call must succeed.
fn configure(fmu: &Fmu, interface: &Interface, arm: &Arm) {
    let controller = interface.by_name("law").is_some();
    let mut reals = vec![
        ("L", arm.l),
        ("m_beam", arm.m_beam),
        ("EI", arm.ei),
        ("m_payload", arm.m_payload),
        ("J_payload", arm.j_payload),
        ("J_h", arm.j_h),
        ("g", arm.g),
    ];
    let zetas: Vec<String> = (1..=arm.n).map(|j| format!("zeta[{j}]")).collect();
    for z in &zetas {
        reals.push((z, arm.zeta));
    }
    if controller {
        reals.extend([
            ("theta_ref", arm.theta_ref),
            ("k_p", arm.k_p),
            ("k_v", arm.k_v),
        ]);
    }
    for (name, v) in reals {
        assert_eq!(fmu.set_real(vr(interface, name), v), OK, "{name} = {v}");
    }
    let mut integers = vec![("model", arm.model), ("mode_shapes", arm.mode_shapes)];
    if controller {
        integers.push(("law", arm.law));
    }
    for (name, v) in integers {
        assert_eq!(fmu.set_integer(vr(interface, name), v), OK, "{name}");
    }
    let b = vr(interface, "geometric_stiffening");
    assert_eq!(fmi2SetBoolean(fmu.c, &b, 1, &(arm.stiffening as i32)), OK);
}

/// The controller of this arm through fmi2ExitInitializationMode: Ok, or Err(the logged reason).
fn controller(arm: &Arm, fmu_type: i32) -> (Fmu, Result<(), String>) {
    let (_, ci) = interfaces(arm.n);
    let fmu = Fmu::instantiate_with("controller", fmu_type, ci.guid).unwrap();
    configure(&fmu, ci, arm);
    assert_eq!(fmu.setup(None, 0.0, None), OK);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    let status = fmi2ExitInitializationMode(fmu.c);
    let result = match status {
        OK => Ok(()),
        ERROR => Err(fmu.last_message()),
        other => panic!(
            "fmi2ExitInitializationMode returned {other}: {:?}",
            fmu.messages()
        ),
    };
    (fmu, result)
}

fn real_array(fmu: &Fmu, interface: &Interface, head: &str, n: usize) -> Vec<f64> {
    let vrs: Vec<u32> = (1..=n)
        .map(|j| vr(interface, &format!("{head}[{j}]")))
        .collect();
    fmu.reals(&vrs)
}

/// The controller's and the plant's omega_clamped for this arm.
fn both_frequencies(arm: &Arm) -> (Vec<f64>, Vec<f64>) {
    let (pi, ci) = interfaces(arm.n);
    let plant = Fmu::instantiate(pi.guid).unwrap();
    configure(&plant, pi, arm);
    plant.initialize();
    // The frequencies exist before initialization ends (and whatever the loop check says).
    let c = Fmu::instantiate(ci.guid).unwrap();
    configure(&c, ci, arm);
    assert_eq!(c.setup(None, 0.0, None), OK);
    assert_eq!(fmi2EnterInitializationMode(c.c), OK);
    (
        real_array(&c, ci, "omega_clamped", arm.n),
        real_array(&plant, pi, "omega_clamped", arm.n),
    )
}

/// Every combination of model, mode shapes, gravity, damping and stiffening on the report's
/// arm: the controller's omega_clamped are the plant's, bit for bit; its figures (model 2,
/// payload shapes: 14.492, 128.97, 370.18 rad/s; model 1: 14.471, 127.52, 381.93) as printed;
/// and the first frequency with payload shapes is the exact frequency equation's (a root of a
/// determinant: no shapes, no quadrature).
#[test]
fn the_controllers_frequencies_are_the_plants_for_every_option() {
    let base = issue_arm();
    for model in [1, 2] {
        for mode_shapes in [1, 2] {
            for (g, zeta, stiffening) in [
                (0.0, 0.0, false),
                (9.81, 0.0, false),
                (0.0, 0.02, false),
                (0.0, 0.0, true),
                (9.81, 0.02, true),
                (-9.81, 0.1, true),
            ] {
                let arm = Arm {
                    model,
                    mode_shapes,
                    g,
                    zeta,
                    stiffening,
                    ..base.clone()
                };
                let (c, p) = both_frequencies(&arm);
                assert_eq!(c, p, "{arm:?}");
            }
        }
    }
    let printed = |model, want: [f64; 3]| {
        let (c, _) = both_frequencies(&Arm {
            model,
            mode_shapes: 2,
            ..base.clone()
        });
        for (got, want) in c.iter().zip(want) {
            let digits = 10f64.powf(want.abs().log10().floor() - 4.0);
            assert!((got - want).abs() <= 0.5 * digits, "model {model}: {c:?}");
        }
        c
    };
    let full = printed(2, [14.492, 128.97, 370.18]);
    printed(1, [14.471, 127.52, 381.93]);
    let params = ArmParams {
        j_h: base.j_h,
        m_beam: base.m_beam,
        m_payload: base.m_payload,
        j_payload: base.j_payload,
        l: base.l,
        ei: base.ei,
        a: vec![1.0; 3],
    };
    let exact = exact_clamped_frequencies(&params, 1)[0];
    let without_jp = exact_clamped_frequencies(
        &ArmParams {
            j_payload: 0.0,
            ..params.clone()
        },
        1,
    )[0];
    eprintln!(
        "omega_clamped[1] = {} rad/s, exact {exact}, relative error {:.2e} (without J_payload the exact one moves {:.2e})",
        full[0],
        (full[0] - exact).abs() / exact,
        (without_jp - exact).abs() / exact
    );
    assert!((full[0] - exact).abs() < 1e-5 * exact);
    assert!((without_jp - exact).abs() > 1e-4 * exact);
}

/// A small deterministic family of arms inside the ranges the property test covers.
fn random_arm(rng: &mut Rng) -> Arm {
    let pick = |rng: &mut Rng, lo: f64, hi: f64| lo + (hi - lo) * rng.next();
    let n = 1 + (rng.next() * 8.0) as usize;
    let j_h = if rng.next() < 0.2 {
        0.0
    } else {
        pick(rng, 0.01, 2.0)
    };
    let g = [0.0, 9.81, -9.81][(rng.next() * 3.0) as usize];
    Arm {
        n: n.min(8),
        l: pick(rng, 0.5, 1.5),
        m_beam: pick(rng, 0.1, 1.0),
        ei: pick(rng, 5.0, 100.0),
        m_payload: pick(rng, 0.0, 0.5),
        j_payload: pick(rng, 0.0, 2e-3),
        j_h,
        model: 1 + (rng.next() < 0.5) as i32,
        mode_shapes: 1 + (rng.next() < 0.5) as i32,
        g,
        zeta: if rng.next() < 0.5 {
            0.0
        } else {
            pick(rng, 0.0, 0.1)
        },
        stiffening: rng.next() < 0.5,
        law: 1 + (rng.next() < 0.7) as i32,
        theta_ref: pick(rng, -FRAC_PI_2, FRAC_PI_2),
        k_p: 16.0,
        k_v: 8.0,
    }
}

#[test]
fn the_controllers_frequencies_are_the_plants_on_random_arms() {
    let mut rng = Rng(0x5eed_0015);
    for _ in 0..40 {
        let arm = random_arm(&mut rng);
        let (c, p) = both_frequencies(&arm);
        assert_eq!(c, p, "{arm:?}");
    }
}

/// Plant and controller FMUs (Co-Simulation) of one arm, wired by name.
struct Loop {
    plant: Fmu,
    controller: Fmu,
    /// (plant output, controller input) value references.
    wires: Vec<(u32, u32)>,
    theta: u32,
    tip: u32,
    torque: (u32, u32),
}

fn cosim(arm: &Arm, theta_start: f64) -> Result<Loop, String> {
    let (pi, ci) = interfaces(arm.n);
    let plant = Fmu::instantiate(pi.guid).unwrap();
    configure(&plant, pi, arm);
    assert_eq!(plant.set_real(vr(pi, "theta_start"), theta_start), OK);
    plant.initialize();
    let (controller, checked) = controller(arm, 1);
    checked?;
    let (outs, ins) = measured(pi, ci);
    Ok(Loop {
        wires: outs.into_iter().zip(ins).collect(),
        theta: vr(pi, "theta"),
        tip: vr(pi, "tip_deflection"),
        torque: (vr(ci, "torque"), vr(pi, "torque")),
        plant,
        controller,
    })
}

/// Runs the loop at step `h` for `seconds`; (theta at each step end, largest |tip deflection|).
/// Every step must return fmi2OK, or with `warn` also fmi2Warning (a validity breach the plant
/// reports and integrates through).
fn run(lp: &Loop, h: f64, seconds: f64, warn: bool) -> (Vec<f64>, f64) {
    let mut theta = Vec::new();
    let mut tip: f64 = 0.0;
    for k in 0..(seconds / h).round() as usize {
        for &(from, to) in &lp.wires {
            assert_eq!(lp.controller.set_real(to, lp.plant.get_real(from)), OK);
        }
        let t = lp.controller.get_real(lp.torque.0);
        assert_eq!(lp.plant.set_real(lp.torque.1, t), OK);
        let status = lp.plant.step(k as f64 * h, h);
        assert!(
            status == OK || (warn && status == WARNING),
            "t = {}: {:?}",
            k as f64 * h,
            lp.plant.messages()
        );
        assert_eq!(lp.controller.step(k as f64 * h, h), OK);
        theta.push(lp.plant.get_real(lp.theta));
        tip = tip.max(lp.plant.get_real(lp.tip).abs());
    }
    (theta, tip)
}

fn design_of(arm: &Arm, variant: ModelVariant, target: f64) -> (CompositeDesign, ArmDynamics) {
    let mut params = ArmParams {
        j_h: arm.j_h,
        m_beam: arm.m_beam,
        m_payload: arm.m_payload,
        j_payload: arm.j_payload,
        l: arm.l,
        ei: arm.ei,
        a: vec![1.42, 4.11, 7.190335][..arm.n].to_vec(),
    };
    if arm.mode_shapes == 2 {
        params.a = payload_eigenvalues(&params, arm.n);
    }
    let options = PhysicsOptions {
        geometric_stiffening: arm.stiffening,
        zeta: vec![arm.zeta; arm.n],
        g: arm.g,
    };
    let mats = ArmMatrices::new(&params);
    let gains = ControlParams {
        k_p: arm.k_p,
        k_v: arm.k_v,
        ..ControlParams::paper()
    };
    let plant_variant = ModelVariant::from_fmi(arm.model).unwrap();
    (
        CompositeDesign::for_plant(&mats, &gains, &options, variant, target).unwrap(),
        ArmDynamics::with_options(&params, plant_variant, &options).unwrap(),
    )
}

/// The composite loop of `d` and `plant` with the torque held over steps of `h`, from rest at
/// theta = 0 to `theta_ref`: theta at each step end.
fn simulate(
    d: &CompositeDesign,
    plant: &ArmDynamics,
    theta_ref: f64,
    h: f64,
    seconds: f64,
) -> Vec<f64> {
    let n = plant.n;
    let mut plant = plant.clone();
    let mut y = vec![0.0; 2 * (n + 1)];
    let mut solver = Dopri5::new(y.len());
    let reference = Reference {
        theta: theta_ref,
        ..Reference::default()
    };
    let mut out = Vec::new();
    for k in 0..(seconds / h).round() as usize {
        let state = ArmMeasurement {
            theta: y[0],
            theta_dot: y[n + 1],
            delta: &y[1..=n],
            delta_dot: &y[n + 2..],
        };
        let Ok(torque) = d.composite(reference, &state) else {
            break;
        };
        plant.torque = torque;
        let t = k as f64 * h;
        if solver
            .advance(&plant, &mut y, t, t + h, Tolerance::from_rtol(1e-9))
            .is_err()
        {
            break;
        }
        out.push(y[0]);
    }
    out
}

fn window(theta: &[f64], h: f64, from: f64, to: f64) -> (f64, f64) {
    let slice = &theta[(from / h) as usize..((to / h) as usize).min(theta.len())];
    let lo = slice.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = slice.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo, hi)
}

/// Payload mode shapes on the full model (the report's arm, composite, 0.2 ms): a design on the
/// paper's diagonal K puts a loop pole at +24.27 +- 78.81j rad/s (the runaway: theta 40 rad and
/// the tip 1153 m in 3 s); the design on the full model's K has none right of -1.9, and the
/// FMUs' loop settles at the target with the beam inside its small-deflection range.
#[test]
fn the_payload_runaway_settles() {
    let arm = Arm {
        mode_shapes: 2,
        ..issue_arm()
    };
    let (paper_k, plant) = design_of(&arm, ModelVariant::Paper, arm.theta_ref);
    let before = linearize(&paper_k, true, &plant, arm.theta_ref).unwrap();
    let (full_k, _) = design_of(&arm, ModelVariant::Full, arm.theta_ref);
    let after = linearize(&full_k, true, &plant, arm.theta_ref).unwrap();
    let (b, a) = (before.rightmost(), after.rightmost());
    eprintln!(
        "rightmost loop pole: diagonal K {:.4} +- {:.4}j, full K {:.4} +- {:.4}j rad/s",
        b.re,
        b.im.abs(),
        a.re,
        a.im.abs()
    );
    assert!((b.re - 24.27).abs() < 0.01 && (b.im.abs() - 78.81).abs() < 0.01);
    assert!(a.re < -1.9, "{a}");

    let lp = cosim(&arm, 0.0).unwrap();
    let h = 2e-4;
    let (theta, tip) = run(&lp, h, 3.0, false);
    let (lo, hi) = window(&theta, h, 2.5, 3.0);
    eprintln!(
        "payload shapes, full model, 0.2 ms: theta in [{lo}, {hi}] over 2.5..3 s, |tip| <= {tip} m"
    );
    assert!((lo - FRAC_PI_2).abs() < 5e-3 && (hi - FRAC_PI_2).abs() < 5e-3);
    assert!(tip < 0.1 * arm.l, "{tip}");
}

/// Given shapes, g = 9.81, zeta = 0.02, stiffening, composite to pi/2: the weight's axial force
/// softens the upright beam to K - g Gg. A fast design on the unloaded K (what the law did when
/// it was designed at rest without gravity's geometric stiffness) leaves the loop's slow pair at
/// +0.566 +- 3.442j rad/s (diagonal K) and the rotating beam's stiffening bounds the growth: theta
/// swings 1.165..1.977 rad from 6 to 8 s. Designed on the loaded stiffness at the target the pair
/// is at -2.462 +- 5.456j and the FMUs' loop settles.
#[test]
fn the_upright_limit_cycle_settles() {
    let arm = Arm {
        g: 9.81,
        zeta: 0.02,
        stiffening: true,
        ..issue_arm()
    };
    // Target 0: sin 0 = 0, the unloaded stiffness; the paper's diagonal K is that law exactly.
    let (unloaded, plant) = design_of(&arm, ModelVariant::Paper, 0.0);
    let before = linearize(&unloaded, true, &plant, arm.theta_ref).unwrap();
    let h = 1e-3;
    let swing = simulate(&unloaded, &plant, arm.theta_ref, h, 8.0);
    let (lo, hi) = window(&swing, h, 6.0, 8.0);
    let (loaded, _) = design_of(&arm, ModelVariant::Full, arm.theta_ref);
    let after = linearize(&loaded, true, &plant, arm.theta_ref).unwrap();
    let (b, a) = (before.rightmost(), after.rightmost());
    eprintln!(
        "unloaded design: pole {:.4} +- {:.4}j, theta in [{lo:.3}, {hi:.3}] over 6..8 s; loaded: pole {:.4} +- {:.4}j",
        b.re,
        b.im.abs(),
        a.re,
        a.im.abs()
    );
    assert!(b.re > 0.5 && (lo - 1.17).abs() < 0.01 && (hi - 1.98).abs() < 0.01);
    assert!(a.re < -2.0, "{a}");

    let lp = cosim(&arm, 0.0).unwrap();
    // The step to pi/2 bends this soft beam past 0.1 L for a moment (0.0805 m at 0.074 s).
    let (theta, tip) = run(&lp, h, 8.0, true);
    let (lo, hi) = window(&theta, h, 6.0, 8.0);
    eprintln!("FMUs: theta in [{lo}, {hi}] over 6..8 s, |tip| <= {tip} m");
    assert!((lo - FRAC_PI_2).abs() < 1e-4 && (hi - FRAC_PI_2).abs() < 1e-4);
}

/// A rigid loop faster than the beam (k_p = 900, k_v = 60: 30 rad/s against a first clamped
/// frequency of 14.5 rad/s) has no time-scale separation left: the composite design's loop is
/// unstable, fmi2ExitInitializationMode says so with the pole, and a simulation of that design
/// (the library, no FMU check in the way) indeed runs away. A beam that buckles upright under
/// its weight is refused at an upright target and accepted hanging.
#[test]
fn exit_initialization_refuses_a_loop_that_cannot_be_stable() {
    let arm = Arm {
        k_p: 900.0,
        k_v: 60.0,
        ..issue_arm()
    };
    for fmu_type in [0, 1] {
        let (_, result) = controller(&arm, fmu_type);
        let why = result.unwrap_err();
        eprintln!("{why}");
        assert!(
            why.contains("right half plane")
                && why.contains("theta_ref = 1.57")
                && why.contains("rad/s"),
            "{why}"
        );
    }
    // The pair at 0.525 +- 13.15j rad/s grows into a swing the nonlinear terms bound.
    let (d, plant) = design_of(&arm, ModelVariant::Full, arm.theta_ref);
    let h = 1e-4;
    let theta = simulate(&d, &plant, arm.theta_ref, h, 6.0);
    let swing = |from, to| {
        let (lo, hi) = window(&theta, h, from, to);
        (lo - FRAC_PI_2).abs().max((hi - FRAC_PI_2).abs())
    };
    let (early, late) = (swing(2.0, 4.0), swing(4.0, 6.0));
    eprintln!("refused design simulated: |theta - theta_ref| up to {early} over 2..4 s, {late} over 4..6 s");
    assert!(early > 0.3 && late > 0.3, "{early} {late}");

    let soft = Arm {
        ei: 0.5,
        g: 9.81,
        stiffening: true,
        ..issue_arm()
    };
    let why = controller(&soft, 1).1.unwrap_err();
    assert!(why.contains("buckles under its own weight"), "{why}");
    controller(
        &Arm {
            theta_ref: -FRAC_PI_2,
            ..soft
        },
        1,
    )
    .1
    .unwrap();
}

/// The loop A_cl = A + B dT/dy assembled from the FMUs alone: the ME plant's directional
/// derivatives of its derivatives in its states and torque, the controller's of its torque in
/// its inputs, at the equilibrium found by Newton on the plant's derivatives under the
/// controller's torque. Returns the poles, or None where Newton does not settle.
fn fmu_loop_poles(arm: &Arm, c: &Fmu) -> Option<Vec<nalgebra::Complex<f64>>> {
    let (pi, ci) = interfaces(arm.n);
    let n = arm.n;
    let plant = Fmu::instantiate_me(pi.guid).unwrap();
    configure(&plant, pi, arm);
    plant.start_continuous_time();
    let m = 2 * (n + 1);
    // y in the order (theta, delta, theta_dot, delta_dot), by name.
    let mut names = vec!["theta".to_string()];
    names.extend((1..=n).map(|j| format!("delta[{j}]")));
    names.push("theta_dot".into());
    names.extend((1..=n).map(|j| format!("delta_dot[{j}]")));
    let state_vr: Vec<u32> = names.iter().map(|s| vr(pi, s)).collect();
    let slot: Vec<usize> = state_vr
        .iter()
        .map(|v| pi.states.iter().position(|s| s == v).unwrap())
        .collect();
    let input_vr: Vec<u32> = names.iter().map(|s| vr(ci, s)).collect();
    let (torque_c, torque_p) = (vr(ci, "torque"), vr(pi, "torque"));
    let eval = |y: &[f64]| -> (Vec<f64>, DMatrix<f64>) {
        let mut x = vec![0.0; m];
        for i in 0..m {
            x[slot[i]] = y[i];
            assert_eq!(c.set_real(input_vr[i], y[i]), OK);
        }
        let t = c.get_real(torque_c);
        assert_eq!(plant.set_real(torque_p, t), OK);
        assert_eq!(plant.set_states(&x), OK);
        let dx = plant.derivatives(m);
        let dy: Vec<f64> = (0..m).map(|i| dx[slot[i]]).collect();
        let der_vr: Vec<u32> = (0..m).map(|i| pi.derivatives[slot[i]]).collect();
        let dt: Vec<f64> = input_vr
            .iter()
            .map(|&u| c.directional(&[torque_c], &[u], &[1.0])[0])
            .collect();
        let b = plant.directional(&der_vr, &[torque_p], &[1.0]);
        let mut a = DMatrix::zeros(m, m);
        for j in 0..m {
            let col = plant.directional(&der_vr, &[state_vr[j]], &[1.0]);
            for i in 0..m {
                a[(i, j)] = col[i] + b[i] * dt[j];
            }
        }
        (dy, a)
    };
    let mut y = vec![0.0; m];
    y[0] = arm.theta_ref;
    let q = n + 1;
    for _ in 0..30 {
        let (dy, a) = eval(&y);
        let jac = a.view((q, 0), (q, q)).into_owned();
        let step = jac.lu().solve(&DVector::from_column_slice(&dy[q..]))?;
        for i in 0..q {
            y[i] -= step[i];
        }
        if step.norm() < 1e-13 * (1.0 + y[0].abs()) {
            break;
        }
    }
    let (dy, a) = eval(&y);
    let scale = a.iter().map(|v| v.abs()).fold(0.0, f64::max);
    if dy.iter().any(|v| v.abs() > 1e-8 * scale) {
        return None;
    }
    eigenvalues(&a)
}

/// Seeded random arms over every option (N = 1..8, both models, both mode shapes, gravity up,
/// down or off, damping, stiffening, both laws, J_h from 0): each design either passes
/// fmi2ExitInitializationMode, and then the loop assembled from the two FMUs' directional
/// derivatives has no pole right of the imaginary axis (for N <= 2 also a simulation of the
/// design from 0.05 rad off the target decays), or is refused with a reason that names the
/// rule and the numbers.
#[test]
fn random_arms_are_stable_or_refused_with_a_reason() {
    let mut rng = Rng(0xf1e5_a2b0);
    let (mut passed, mut refused) = (0, 0);
    for case in 0..60 {
        let arm = random_arm(&mut rng);
        let (c, result) = controller(&arm, 0);
        match result {
            Err(why) => {
                refused += 1;
                eprintln!("case {case} refused: {why}\n  {arm:?}");
                assert!(
                    why.contains("right half plane")
                        || why.contains("buckles")
                        || why.contains("no equilibrium")
                        || why.contains("not positive definite"),
                    "case {case}: {why}"
                );
            }
            Ok(()) => {
                passed += 1;
                let mut info = Fmi2EventInfo::default();
                assert_eq!(fmi2NewDiscreteStates(c.c, &mut info), OK);
                assert_eq!(fmi2EnterContinuousTimeMode(c.c), OK);
                let poles = fmu_loop_poles(&arm, &c).unwrap_or_else(|| {
                    panic!("case {case}: no equilibrium through the FMUs: {arm:?}")
                });
                let fastest = poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
                let right = poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max);
                assert!(
                    right <= 10.0 * MARGINAL_SHARE * fastest,
                    "case {case}: pole at {right} accepted: {arm:?}"
                );
                if arm.n <= 2 && arm.law == 2 {
                    let variant = ModelVariant::from_fmi(arm.model).unwrap();
                    let (d, plant) = design_of(&arm, variant, arm.theta_ref);
                    let h = (0.1 / fastest).min(1e-3);
                    let theta = simulate_from(&d, &plant, &arm, h, 3.0);
                    let err = (theta - arm.theta_ref).abs();
                    assert!(
                        err < 0.05,
                        "case {case}: 0.05 rad off became {err}: {arm:?}"
                    );
                }
            }
        }
    }
    eprintln!("random arms: {passed} passed the loop check, {refused} refused");
    assert!(passed > 0);
}

/// The composite loop from rest 0.05 rad below the target at the plant's static sag there
/// (found by simulating a long settle is not needed: the loop's own equilibrium attracts);
/// theta at the end.
fn simulate_from(d: &CompositeDesign, plant: &ArmDynamics, arm: &Arm, h: f64, seconds: f64) -> f64 {
    let lin = linearize(d, true, plant, arm.theta_ref).unwrap();
    let n = plant.n;
    let mut plant = plant.clone();
    let mut y = lin.equilibrium.clone();
    y[0] -= 0.05;
    let mut solver = Dopri5::new(y.len());
    let reference = Reference {
        theta: arm.theta_ref,
        ..Reference::default()
    };
    for k in 0..(seconds / h).round() as usize {
        let state = ArmMeasurement {
            theta: y[0],
            theta_dot: y[n + 1],
            delta: &y[1..=n],
            delta_dot: &y[n + 2..],
        };
        plant.torque = d.composite(reference, &state).unwrap();
        let t = k as f64 * h;
        solver
            .advance(&plant, &mut y, t, t + h, Tolerance::from_rtol(1e-9))
            .unwrap();
    }
    y[0]
}
