//! fmi3GetDirectionalDerivative and fmi3GetAdjointDerivative against a second method: central
//! differences of the values the FMU gives, and against each other (v' (J w) = (v' J) w, to
//! round-off); fmi3GetVariableDependencies against the Jacobian's sparsity, for 1, 2, 5 and 8
//! modes.

use flexarm_fmu::fmi3::interface::{ARM_CONTROLLER_FMI3, FLEXIBLE_ARM_FMI3};
use flexarm_fmu::test_kit::fmi3::*;

const PLANT_UNKNOWNS: [&str; 9] = [
    "der(theta)",
    "der(delta)",
    "der(theta_dot)",
    "der(delta_dot)",
    "tip_x",
    "tip_y",
    "tip_deflection",
    "tip_velocity",
    "tip_acceleration",
];
const PLANT_KNOWNS: [&str; 5] = ["theta", "delta", "theta_dot", "delta_dot", "torque"];
const CONTROLLER_KNOWNS: [&str; 7] = [
    "theta_ref",
    "theta_ref_dot",
    "theta_ref_ddot",
    "theta",
    "theta_dot",
    "delta",
    "delta_dot",
];

fn vrs(fmu: &Fmu3, names: &[&str]) -> Vec<u32> {
    names.iter().map(|n| fmu.vr(n)).collect()
}

fn count(fmu: &Fmu3, names: &[&str]) -> usize {
    names.iter().map(|n| fmu.size(n)).sum()
}

/// J w and v' J through the FMU.
fn products(
    fmu: &Fmu3,
    unknowns: &[&str],
    knowns: &[&str],
    w: &[f64],
    v: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let (u, k) = (vrs(fmu, unknowns), vrs(fmu, knowns));
    let mut jw = vec![0.0; v.len()];
    let mut vj = vec![0.0; w.len()];
    {
        let s = x::fmi3GetDirectionalDerivative(
            fmu.c,
            u.as_ptr(),
            u.len(),
            k.as_ptr(),
            k.len(),
            w.as_ptr(),
            w.len(),
            jw.as_mut_ptr(),
            jw.len(),
        );
        assert_eq!(s, OK, "{:?}", fmu.messages());
        let s = x::fmi3GetAdjointDerivative(
            fmu.c,
            u.as_ptr(),
            u.len(),
            k.as_ptr(),
            k.len(),
            v.as_ptr(),
            v.len(),
            vj.as_mut_ptr(),
            vj.len(),
        );
        assert_eq!(s, OK, "{:?}", fmu.messages());
    }
    (jw, vj)
}

fn values(fmu: &Fmu3, names: &[&str]) -> Vec<f64> {
    names.iter().flat_map(|n| fmu.get(n)).collect()
}

/// A deterministic sequence in (-1, 1).
fn pseudo(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
        .collect()
}

/// A plant in Continuous-Time Mode at a state away from rest (full model, stiffening and
/// damping on, so that every term of the equations is exercised).
fn plant_at(n: u64) -> (Fmu3, Vec<f64>) {
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::ME);
    assert_eq!(fmu.set_n_modes(n), OK);
    let stiff = fmu.vr("geometric_stiffening");
    assert_eq!(x::fmi3SetBoolean(fmu.c, &stiff, 1, &1, 1), OK);
    assert_eq!(fmu.set("zeta", &vec![0.02; n as usize]), OK);
    assert_eq!(fmu.set("g", &[9.81]), OK);
    fmu.initialize();
    assert_eq!(x::fmi3EnterContinuousTimeMode(fmu.c), OK);
    let nx = 2 + 2 * n as usize;
    let r = pseudo(n, nx);
    let mut x0 = vec![0.0; nx];
    x0[0] = 0.7 + 0.1 * r[0];
    x0[n as usize + 1] = 1.3 * r[1];
    for j in 0..n as usize {
        x0[1 + j] = 2e-3 * r[(2 + j) % nx] / (j + 1) as f64;
        x0[n as usize + 2 + j] = 5e-2 * r[(3 + j) % nx] / (j + 1) as f64;
    }
    assert_eq!(x::fmi3SetContinuousStates(fmu.c, x0.as_ptr(), nx), OK);
    assert_eq!(fmu.set("torque", &[0.8]), OK);
    (fmu, x0)
}

/// Central differences of fourth order (five points) of the unknowns along known element `k`
/// (states then torque): the high modes' accelerations are large, and the step must be large
/// enough for round-off to stay below the comparison's tolerance.
fn plant_column_fd(fmu: &Fmu3, x0: &[f64], k: usize) -> Vec<f64> {
    let nx = x0.len();
    let h = if k < nx {
        1e-4 * x0[k].abs().max(1e-2)
    } else {
        1e-4
    };
    let eval = |d: f64| {
        let mut x1 = x0.to_vec();
        let mut torque = 0.8;
        if k < nx {
            x1[k] += d;
        } else {
            torque += d;
        }
        assert_eq!(x::fmi3SetContinuousStates(fmu.c, x1.as_ptr(), nx), OK);
        assert_eq!(fmu.set("torque", &[torque]), OK);
        values(fmu, &PLANT_UNKNOWNS)
    };
    let (p2, p1, m1, m2) = (eval(2.0 * h), eval(h), eval(-h), eval(-2.0 * h));
    let column = (0..p1.len())
        .map(|i| (-p2[i] + 8.0 * p1[i] - 8.0 * m1[i] + m2[i]) / (12.0 * h))
        .collect();
    eval(0.0);
    column
}

fn close(a: &[f64], b: &[f64], rtol: f64, what: &str) {
    let scale = a.iter().chain(b).fold(1e-12f64, |m, v| m.max(v.abs()));
    for (i, (p, q)) in a.iter().zip(b).enumerate() {
        assert!(
            (p - q).abs() <= rtol * scale,
            "{what}[{i}]: {p} vs {q} (scale {scale})"
        );
    }
}

#[test]
fn the_plants_directional_derivative_is_its_central_difference_for_1_2_5_8_modes() {
    for n in [1u64, 2, 5, 8] {
        let (fmu, x0) = plant_at(n);
        let nk = count(&fmu, &PLANT_KNOWNS);
        let nu = count(&fmu, &PLANT_UNKNOWNS);
        assert_eq!(nk, 3 + 2 * n as usize);
        for k in 0..nk {
            let mut e = vec![0.0; nk];
            e[k] = 1.0;
            let (column, _) = products(&fmu, &PLANT_UNKNOWNS, &PLANT_KNOWNS, &e, &vec![0.0; nu]);
            let fd = plant_column_fd(&fmu, &x0, k);
            close(&column, &fd, 2e-6, &format!("n_modes = {n}, column {k}"));
        }
    }
}

#[test]
fn the_adjoint_is_the_transpose_product_of_the_same_jacobian() {
    for n in [1u64, 2, 5, 8] {
        let (fmu, _) = plant_at(n);
        let nk = count(&fmu, &PLANT_KNOWNS);
        let nu = count(&fmu, &PLANT_UNKNOWNS);
        for trial in 0..5 {
            let w = pseudo(100 + trial, nk);
            let v = pseudo(200 + trial, nu);
            let (jw, vj) = products(&fmu, &PLANT_UNKNOWNS, &PLANT_KNOWNS, &w, &v);
            let a: f64 = v.iter().zip(&jw).map(|(a, b)| a * b).sum();
            let b: f64 = vj.iter().zip(&w).map(|(a, b)| a * b).sum();
            let scale = v.iter().zip(&jw).map(|(a, b)| (a * b).abs()).sum::<f64>();
            assert!(
                (a - b).abs() <= 1e-13 * scale.max(1e-300),
                "n_modes = {n}: v'(Jw) = {a}, (v'J)w = {b}"
            );
        }
    }
}

#[test]
fn the_controllers_derivatives_against_central_differences_and_each_other() {
    for n in [1u64, 2, 5, 8] {
        let fmu = Fmu3::new(&ARM_CONTROLLER_FMI3, Iface::CS);
        assert_eq!(fmu.set_n_modes(n), OK);
        fmu.initialize();
        let nk = count(&fmu, &CONTROLLER_KNOWNS);
        assert_eq!(nk, 5 + 2 * n as usize);
        let r = pseudo(7 + n, nk);
        let mut u0: Vec<f64> = r.iter().map(|v| 0.3 * v).collect();
        for j in 0..2 * n as usize {
            u0[5 + j] *= 1e-2;
        }
        let set_all = |u: &[f64]| {
            let mut i = 0;
            for name in CONTROLLER_KNOWNS {
                let m = fmu.size(name);
                assert_eq!(fmu.set(name, &u[i..i + m]), OK, "{:?}", fmu.messages());
                i += m;
            }
        };
        set_all(&u0);
        for k in 0..nk {
            let mut e = vec![0.0; nk];
            e[k] = 1.0;
            let (column, _) = products(&fmu, &["torque"], &CONTROLLER_KNOWNS, &e, &[0.0]);
            // The torque reaches 5e5 N m with five modes (the fast gains on delta_dot): a
            // step this large keeps round-off below the tolerance; the law is smooth.
            let h = 1e-3;
            let mut up = u0.clone();
            up[k] += h;
            set_all(&up);
            let plus = fmu.get("torque")[0];
            up[k] -= 2.0 * h;
            set_all(&up);
            let minus = fmu.get("torque")[0];
            set_all(&u0);
            close(
                &column,
                &[(plus - minus) / (2.0 * h)],
                1e-6,
                &format!("controller n_modes = {n}, input {k}"),
            );
        }
        let w = pseudo(300 + n, nk);
        let (jw, vj) = products(&fmu, &["torque"], &CONTROLLER_KNOWNS, &w, &[1.7]);
        let b: f64 = vj.iter().zip(&w).map(|(a, b)| a * b).sum();
        assert!(
            (1.7 * jw[0] - b).abs() <= 1e-13 * b.abs().max(1e-12),
            "{} vs {b}",
            1.7 * jw[0]
        );
    }
}

#[test]
fn variable_dependencies_cover_every_nonzero_of_the_jacobian_element_by_element() {
    for n in [1u64, 2, 5, 8] {
        let (fmu, _) = plant_at(n);
        let nk = count(&fmu, &PLANT_KNOWNS);
        // The known elements as (value reference, element index from 1, 0 for a scalar).
        let mut known_elements = Vec::new();
        for name in PLANT_KNOWNS {
            let array = fmu.iface.by_name(name).unwrap().pattern.is_some();
            for e in 0..fmu.size(name) {
                known_elements.push((fmu.vr(name), if array { e + 1 } else { 0 }));
            }
        }
        let mut columns = Vec::new();
        for k in 0..nk {
            let mut e = vec![0.0; nk];
            e[k] = 1.0;
            let nu = count(&fmu, &PLANT_UNKNOWNS);
            columns.push(products(&fmu, &PLANT_UNKNOWNS, &PLANT_KNOWNS, &e, &vec![0.0; nu]).0);
        }
        let mut row = 0;
        for name in PLANT_UNKNOWNS {
            let vr = fmu.vr(name);
            let rows = fmu.dependencies(vr);
            assert!(rows.iter().all(|r| r.3 == 5), "fmi3Dependent");
            let array = fmu.iface.by_name(name).unwrap().pattern.is_some();
            let listed_in_xml = xml_dependencies(fmu.iface.model_description, vr);
            for e in 0..fmu.size(name) {
                let dependent = if array { e + 1 } else { 0 };
                for (k, column) in columns.iter().enumerate() {
                    let (kvr, kel) = known_elements[k];
                    let listed = rows
                        .iter()
                        .any(|r| r.0 == dependent && r.1 == kvr && r.2 == kel);
                    if column[row].abs() > 0.0 {
                        assert!(
                            listed,
                            "n_modes = {n}: d {name}[{dependent}] / d known {k} = {} is not listed",
                            column[row]
                        );
                    }
                    if listed {
                        assert!(
                            listed_in_xml.contains(&kvr),
                            "{name}: {kvr} not in the XML's dependencies"
                        );
                    }
                }
                row += 1;
            }
        }
    }
}

/// The `dependencies` of the ModelStructure element with this value reference.
fn xml_dependencies(xml: &str, vr: u32) -> Vec<u32> {
    for tag in ["Output", "ContinuousStateDerivative"] {
        let key = format!("<{tag} valueReference=\"{vr}\" dependencies=\"");
        if let Some(at) = xml.find(&key) {
            let rest = &xml[at + key.len()..];
            return rest[..rest.find('"').unwrap()]
                .split_whitespace()
                .map(|v| v.parse().unwrap())
                .collect();
        }
    }
    panic!("{vr} has no dependencies in the XML")
}
