//! Any number of assumed modes: the FMUs `package --modes N` ships (FlexibleArm_<N>modes and
//! ArmController_<N>modes, N = 1..8), through the exported C functions. Their descriptions are
//! generated from the two-mode ones; these tests hold them to the same truths: the scalars keep
//! their value references, ModelStructure matches each variant's Jacobian, the Jacobian's
//! eigenvalues are the variant's natural frequencies and converge to the exact beam's, the
//! two-mode variant is the default FMU bit for bit, and the composite law closes the loop with
//! any N.

use flexarm_fmu::arm::frequency::{clamped_free_roots, exact_free_frequencies};
use flexarm_fmu::arm::{ArmMatrices, ArmParams};
use flexarm_fmu::control::eig::eigenvalues;
use flexarm_fmu::interface::{
    arm_controller, flexible_arm, indexed, Interface, ARM_CONTROLLER_MODES, FLEXIBLE_ARM_MODES,
};
use flexarm_fmu::test_kit::fmi2::*;
use flexarm_fmu::test_kit::vrs::{measured, vr_of};
use flexible_arm::vr;
use nalgebra::DMatrix;
use std::collections::BTreeSet;

/// A mode family's name, `delta[#]` for `delta[2]` and `der(delta_dot[#])` for
/// `der(delta_dot[1])`; None for a scalar.
fn family(name: &str) -> Option<String> {
    let open = name.find('[')?;
    let close = open + name[open..].find(']')?;
    Some(format!("{}[#]{}", &name[..open], &name[close + 1..]))
}

#[test]
fn each_variant_has_n_members_per_family_and_the_scalars_unchanged() {
    let mut guids = BTreeSet::from([flexible_arm::INTERFACE.guid, arm_controller::INTERFACE.guid]);
    for (template, variants) in [
        (&flexible_arm::INTERFACE, &FLEXIBLE_ARM_MODES),
        (&arm_controller::INTERFACE, &ARM_CONTROLLER_MODES),
    ] {
        for (i, v) in variants.iter().enumerate() {
            let n = i + 1;
            assert_eq!(v.modes, n);
            assert_eq!(
                v.model_identifier,
                format!("{}_{n}modes", template.model_identifier)
            );
            assert!(
                guids.insert(v.guid),
                "GUID of {} repeats",
                v.model_identifier
            );
            let in_families = template
                .inputs
                .iter()
                .filter(|&&r| {
                    family(template.variables.iter().find(|x| x.vr == r).unwrap().name).is_some()
                })
                .count();
            assert_eq!(
                v.inputs.len(),
                template.inputs.len() + in_families / template.modes * n - in_families
            );
            for t in template.variables {
                match family(t.name) {
                    None => {
                        let s = v.by_name(t.name).expect("every scalar is kept");
                        assert_eq!(
                            (s.vr, s.ty, s.causality, s.variability, s.initial, s.start),
                            (t.vr, t.ty, t.causality, t.variability, t.initial, t.start),
                            "{} in {}",
                            t.name,
                            v.model_identifier
                        );
                    }
                    Some(f) => {
                        let members: Vec<_> = v
                            .variables
                            .iter()
                            .filter(|x| family(x.name).as_ref() == Some(&f))
                            .collect();
                        assert_eq!(members.len(), n, "{f} in {}", v.model_identifier);
                        for (j, m) in members.iter().enumerate() {
                            assert_eq!(m.name, f.replace('#', &(j + 1).to_string()));
                            assert_eq!((m.ty, m.causality), (t.ty, t.causality));
                        }
                    }
                }
            }
            // The mode eigenvalues start at the paper's two, then the clamped-free roots with the
            // paper's payload ratio (whose first two the paper rounds to 1.42 and 4.11).
            let roots = clamped_free_roots(0.5, 0.0, n);
            for (j, root) in roots.iter().enumerate() {
                let a = v
                    .variables
                    .iter()
                    .find(|x| indexed(x.name) == Some(("a", j)));
                let Some(flexarm_fmu::interface::Start::Number(a)) = a.unwrap().start else {
                    panic!("a[{}] has a numeric start", j + 1)
                };
                let expected = [1.42, 4.11].get(j).copied().unwrap_or(*root);
                assert!((a - expected).abs() < 1e-6, "a[{}] = {a}", j + 1);
            }
        }
    }
}

/// Continuous-Time Mode of the N-mode plant with these parameters.
fn plant(n: usize, model: i32, j_h: f64, j_payload: f64) -> (Fmu, &'static Interface) {
    let interface = FLEXIBLE_ARM_MODES[n - 1];
    let fmu = Fmu::instantiate_me(interface.guid).unwrap();
    assert_eq!(fmu.set_integer(vr::MODEL, model), OK);
    assert_eq!(fmu.set_real(vr::J_H, j_h), OK);
    assert_eq!(fmu.set_real(vr::J_PAYLOAD, j_payload), OK);
    fmu.start_continuous_time();
    (fmu, interface)
}

fn jacobian(fmu: &Fmu, interface: &Interface) -> DMatrix<f64> {
    let nx = interface.states.len();
    let mut a = DMatrix::zeros(nx, nx);
    for k in 0..nx {
        let col = fmu.directional(interface.derivatives, &[interface.states[k]], &[1.0]);
        for i in 0..nx {
            a[(i, k)] = col[i];
        }
    }
    a
}

/// The ME Jacobian at rest of every variant has +-i omega_free[j] as eigenvalues, omega_free
/// equals the assumed-modes frequencies of its a[j], and with the full model they converge from
/// above to the exact hub-beam-tip frequencies as N grows: fast without tip inertia, where the
/// default a[j] are the clamped-free beam's own eigenvalues, slowly with the paper's J_p, which
/// the moment-free shapes (A.1) cannot represent at the tip.
#[test]
fn the_variants_frequencies_are_their_jacobians_and_converge_to_the_exact_beam() {
    for (j_h, j_payload, tolerance) in [
        (2.0, 0.0, [1e-9, 1e-9, 1e-9]),
        (0.0, 0.0, [1e-6, 1e-5, 1e-4]),
        (2.0, 0.001, [1e-5, 2.5e-3, 4e-2]),
        (0.0, 0.001, [1e-3, 2.5e-2, 8e-2]),
    ] {
        let params = ArmParams {
            j_h,
            j_payload,
            ..ArmParams::paper()
        };
        let exact = exact_free_frequencies(&params, 3);
        let mut previous = [f64::INFINITY; 3];
        for n in 1..=8 {
            let (fmu, interface) = plant(n, 2, j_h, j_payload);
            let omega: Vec<f64> = (1..=n)
                .map(|j| fmu.get_real(vr_of(interface, &format!("omega_free[{j}]"))))
                .collect();
            let a: Vec<f64> = (1..=n)
                .map(|j| fmu.get_real(vr_of(interface, &format!("mode_eigenvalue[{j}]"))))
                .collect();
            let independent = ArmMatrices::new(&ArmParams {
                a,
                ..params.clone()
            })
            .free_frequencies(false);
            let mut lambda: Vec<f64> = eigenvalues(&jacobian(&fmu, interface))
                .unwrap()
                .iter()
                .filter(|z| z.im > 1e-6 * omega[0])
                .map(|z| z.im)
                .collect();
            lambda.sort_by(f64::total_cmp);
            assert_eq!(lambda.len(), n, "N = {n}: one conjugate pair per mode");
            for j in 0..n {
                assert!((lambda[j] / omega[j] - 1.0).abs() < 1e-9, "N {n} mode {j}");
                assert!((independent[j + 1] / omega[j] - 1.0).abs() < 1e-12);
            }
            for j in 0..n.min(3) {
                // Rayleigh-Ritz: an upper bound that does not grow with more modes.
                assert!(omega[j] >= exact[j] * (1.0 - 1e-9), "N {n} mode {j}");
                assert!(omega[j] <= previous[j] * (1.0 + 1e-9), "N {n} mode {j}");
                previous[j] = omega[j];
            }
            eprintln!(
                "J_h = {j_h}, J_p = {j_payload}, N = {n}: omega_free {omega:.4?}, exact {exact:.4?}"
            );
        }
        for j in 0..3 {
            let e = previous[j] / exact[j] - 1.0;
            eprintln!(
                "J_h = {j_h}, J_p = {j_payload}: 8 modes' omega_{} is off by {e:.2e}",
                j + 1
            );
            assert!(
                e < tolerance[j],
                "J_h {j_h}, J_p {j_payload}: omega_{} off by {e}",
                j + 1
            );
        }
    }
}

/// ModelStructure's dependencies of the generated descriptions are exact: every partial
/// derivative nonzero somewhere is listed, every listed one is nonzero somewhere.
#[test]
fn generated_dependencies_match_the_jacobian() {
    let mut rng = Rng(5);
    for n in [1, 3, 8] {
        let interface = FLEXIBLE_ARM_MODES[n - 1];
        let nx = interface.states.len();
        let knowns: Vec<u32> = interface
            .states
            .iter()
            .copied()
            .chain([vr::TORQUE])
            .collect();
        let rows = interface
            .output_dependencies
            .iter()
            .chain(interface.derivative_dependencies);
        // (options, hub_clamped): the clamped hub's reaction torque takes the torque directly.
        let fmus: Vec<Fmu> = [(false, 0), (true, 0), (true, 1)]
            .iter()
            .map(|&(options, clamped)| {
                let fmu = Fmu::instantiate_me(interface.guid).unwrap();
                assert_eq!(fmu.set_integer(vr::MODEL, 2), OK);
                assert_eq!(fmi2SetBoolean(fmu.c, &vr::HUB_CLAMPED, 1, &clamped), OK);
                if options {
                    assert_eq!(fmu.set_real(vr::G, 9.81), OK);
                    assert_eq!(fmu.set_real(vr_of(interface, "zeta[1]"), 0.02), OK);
                }
                fmu.start_continuous_time();
                assert_eq!(fmu.set_real(vr::TORQUE, 1.0), OK);
                fmu
            })
            .collect();
        for &(unknown, listed) in rows {
            let mut seen = BTreeSet::new();
            for fmu in &fmus {
                for _ in 0..3 {
                    let x: Vec<f64> = (0..nx)
                        .map(|k| match k {
                            0 => rng.sym(3.0),
                            k if k == n + 1 => rng.sym(20.0),
                            k if k <= n => rng.sym(0.01),
                            _ => rng.sym(0.1),
                        })
                        .collect();
                    assert_eq!(fmu.set_states(&x), OK);
                    for &known in &knowns {
                        if fmu.directional(&[unknown], &[known], &[1.0])[0] != 0.0 {
                            assert!(listed.contains(&known), "N {n}: {unknown} on {known}");
                            seen.insert(known);
                        }
                    }
                }
            }
            let listed: BTreeSet<u32> = listed.iter().copied().collect();
            assert_eq!(seen, listed, "N {n}: vr {unknown}");
        }
    }
}

/// The two-mode variant is the default FMU under other value references: the same motion to the
/// last bit, and the same controller torque.
#[test]
fn the_two_mode_variant_is_the_default_fmu() {
    let two = FLEXIBLE_ARM_MODES[1];
    let run = |interface: &Interface| -> Vec<f64> {
        let fmu = Fmu::instantiate(interface.guid).unwrap();
        assert_eq!(fmu.set_real(vr_of(interface, "delta_start[2]"), 1e-4), OK);
        fmu.initialize();
        let mut out = Vec::new();
        for k in 0..200 {
            assert_eq!(fmu.set_real(vr::TORQUE, (k as f64 * 0.05).sin()), OK);
            assert_eq!(fmu.step(k as f64 * 1e-3, 1e-3), OK);
            for name in ["theta", "delta[1]", "delta[2]", "delta_dot[2]", "tip_y"] {
                out.push(fmu.get_real(vr_of(interface, name)));
            }
        }
        out
    };
    assert_eq!(run(&flexible_arm::INTERFACE), run(two));

    let controller = |interface: &Interface| -> f64 {
        let fmu = Fmu::instantiate(interface.guid).unwrap();
        fmu.initialize();
        for (name, value) in [("theta", 0.3), ("delta[1]", 1e-3), ("delta_dot[2]", -2e-3)] {
            assert_eq!(fmu.set_real(vr_of(interface, name), value), OK);
        }
        fmu.get_real(arm_controller::vr::TORQUE)
    };
    assert_eq!(
        controller(&arm_controller::INTERFACE),
        controller(ARM_CONTROLLER_MODES[1])
    );
}

/// Plant and composite controller with N modes, connected by name (J_h = 2): the paper's 90
/// degree step settles for every N, and the modes beyond the second, which the fast design
/// controls too, carry almost nothing. The LQR weighs every mode alike, so its fastest pole
/// (`fast_pole_max`) grows with the highest mode and the communication step must shrink with
/// it: h fast_pole_max <= 0.5 (1 ms up to N = 2).
#[test]
fn the_composite_law_closes_the_loop_with_any_number_of_modes() {
    for n in [1, 3, 5, 8] {
        let (p_if, c_if) = (FLEXIBLE_ARM_MODES[n - 1], ARM_CONTROLLER_MODES[n - 1]);
        let plant = Fmu::instantiate(p_if.guid).unwrap();
        let controller = Fmu::instantiate(c_if.guid).unwrap();
        assert_eq!(plant.set_integer(vr::MODEL, 1), OK);
        plant.initialize();
        controller.initialize();
        let k_pf: Vec<f64> = (1..=n)
            .map(|j| controller.get_real(vr_of(c_if, &format!("k_pf[{j}]"))))
            .collect();
        assert!(k_pf.iter().all(|k| k.is_finite()), "{k_pf:?}");
        let (outs, ins) = measured(p_if, c_if);
        let pole = controller.get_real(arm_controller::vr::FAST_POLE_MAX);
        let per_ms = (1e-3 * pole / 0.5).ceil().max(1.0) as usize;
        let h = 1e-3 / per_ms as f64;
        let mut peak_high = 0.0f64;
        for k in 0..5000 * per_ms {
            for (&from, &to) in outs.iter().zip(&ins) {
                assert_eq!(controller.set_real(to, plant.get_real(from)), OK);
            }
            let torque = controller.get_real(arm_controller::vr::TORQUE);
            assert_eq!(plant.set_real(vr::TORQUE, torque), OK);
            assert_eq!(
                plant.step(k as f64 * h, h),
                OK,
                "N {n}: {:?}",
                plant.messages()
            );
            assert_eq!(controller.step(k as f64 * h, h), OK);
            for j in 3..=n {
                peak_high =
                    peak_high.max(plant.get_real(vr_of(p_if, &format!("delta[{j}]"))).abs());
            }
        }
        let theta = plant.get_real(vr::THETA);
        let delta1 = plant.get_real(vr_of(p_if, "delta[1]"));
        eprintln!(
            "N = {n}, h = {h:e} s: theta(5 s) = {theta}, delta[1] = {delta1:e}, |delta[3..]| <= {peak_high:e}"
        );
        assert!(
            (theta - std::f64::consts::FRAC_PI_2).abs() < 2e-3,
            "N {n}: {theta}"
        );
        assert!(delta1.abs() < 1e-4, "N {n}: {delta1}");
        assert!(peak_high < 1e-4, "N {n}: {peak_high}");
    }
}
