//! FMI 3.0 InitialUnknowns and their dependencies: the XML's lists, fmi3GetVariableDependencies
//! before fmi3ExitInitializationMode, and the FMI 2.0 variant of the same N agree element by
//! element for 1, 2, 5 and 8 modes; and which initial unknowns depend on the structural
//! parameter `n_modes` is checked against the values themselves (same knowns, one mode more).

use flexarm_fmu::blocks::with_modes;
use flexarm_fmu::fmi3::interface::{Fmi3Causality, Fmi3Interface, Fmi3Type, ALL};
use flexarm_fmu::test_kit::fmi3::*;
use std::collections::BTreeSet;

/// The FMI 3.0 name and element (from 1; 0 for a scalar) of an FMI 2.0 variant's variable:
/// `der(delta_dot[3])` is element 3 of `der(delta_dot)`.
fn fmi3_element(name: &str) -> (String, usize) {
    match (name.find('['), name.find(']')) {
        (Some(open), Some(close)) => (
            format!("{}{}", &name[..open], &name[close + 1..]),
            name[open + 1..close].parse().unwrap(),
        ),
        _ => (name.to_string(), 0),
    }
}

fn xml_initial_dependencies(xml: &str, vr: u32) -> BTreeSet<u32> {
    let key = format!("<InitialUnknown valueReference=\"{vr}\" dependencies=\"");
    let at = xml
        .find(&key)
        .unwrap_or_else(|| panic!("InitialUnknown {vr} has no dependencies in the XML"));
    let rest = &xml[at + key.len()..];
    rest[..rest.find('"').unwrap()]
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect()
}

/// fmi3GetVariableDependencies' rows: (element of the dependent, independent, its element).
fn runtime_dependencies(fmu: &Fmu3, vr: u32) -> BTreeSet<(usize, u32, usize)> {
    let rows = fmu.dependencies(vr);
    assert!(rows.iter().all(|r| r.3 == 5), "fmi3Dependent");
    let set: BTreeSet<_> = rows.iter().map(|r| (r.0, r.1, r.2)).collect();
    assert_eq!(set.len(), rows.len(), "no row twice");
    set
}

/// The FMI 2.0 N-mode variant's InitialUnknowns, in FMI 3.0 terms, with `n_modes` added where
/// the FMI 3.0 table says the unknown depends on it.
fn expected_rows(
    iface: &'static Fmi3Interface,
    n: usize,
    vr: u32,
) -> BTreeSet<(usize, u32, usize)> {
    let registered = with_modes(n).unwrap();
    let variant = registered
        .iter()
        .find(|r| {
            r.interface
                .model_identifier
                .starts_with(iface.model_identifier)
        })
        .unwrap()
        .interface;
    let name = iface.variables.iter().find(|v| v.vr == vr).unwrap().name;
    let fmi3_vr = |name: &str| iface.by_name(name).unwrap_or_else(|| panic!("{name}")).vr;
    let mut rows = BTreeSet::new();
    for &(unknown, deps) in variant.initial_dependencies {
        let u = variant.variables.iter().find(|v| v.vr == unknown).unwrap();
        let (u_name, u_element) = fmi3_element(u.name);
        if u_name != name {
            continue;
        }
        for &d in deps {
            let k = variant.variables.iter().find(|v| v.vr == d).unwrap();
            let (k_name, k_element) = fmi3_element(k.name);
            rows.insert((u_element, fmi3_vr(&k_name), k_element));
        }
        if iface.n_modes_dependents.contains(&vr) {
            rows.insert((u_element, iface.n_modes_vr, 0));
        }
    }
    rows
}

#[test]
fn initial_dependencies_agree_in_the_xml_at_run_time_and_with_the_fmi2_variant() {
    for iface in ALL {
        for n in [1u64, 2, 5, 8] {
            let fmu = Fmu3::new(iface, Iface::ME);
            assert_eq!(fmu.set_n_modes(n), OK);
            for in_init in [false, true] {
                if in_init {
                    assert_eq!(fmu.enter_init(), OK);
                }
                for &vr in iface.initial_unknowns {
                    let rows = runtime_dependencies(&fmu, vr);
                    let expected = expected_rows(iface, n as usize, vr);
                    assert_eq!(
                        rows, expected,
                        "{} {vr}, n_modes = {n}",
                        iface.model_identifier
                    );
                    let whole: BTreeSet<u32> = rows.iter().map(|r| r.1).collect();
                    let xml = xml_initial_dependencies(iface.model_description, vr);
                    // The XML does not follow the resizing (2.2.10): it lists what any N
                    // depends on; one mode loses couplings that two or more have.
                    assert!(whole.is_subset(&xml), "{vr}: {whole:?} in {xml:?}");
                    if n >= 2 {
                        assert_eq!(whole, xml, "{} {vr}, n_modes = {n}", iface.model_identifier);
                    }
                    assert_eq!(
                        xml.contains(&iface.n_modes_vr),
                        iface.n_modes_dependents.contains(&vr)
                    );
                }
            }
            assert_eq!(x::fmi3ExitInitializationMode(fmu.c), OK);
            // After initialization the runtime dependencies hold: an unknown of initialization
            // only (a calculated parameter) has none to give.
            for &vr in iface.initial_unknowns {
                let mut count = 0;
                let s = x::fmi3GetNumberOfVariableDependencies(fmu.c, vr, &mut count);
                let runtime =
                    iface.outputs.contains(&vr) || iface.continuous_state_derivatives.contains(&vr);
                assert_eq!(s == OK, runtime, "{vr}: {}", fmu.last());
                if runtime {
                    assert!(runtime_dependencies(&fmu, vr)
                        .iter()
                        .all(|r| r.1 != iface.n_modes_vr));
                }
            }
            fmu.free();
        }
    }
}

/// An instance with `n` modes, every known of Initialization Mode away from its start (mode j's
/// values a function of j alone, so that two mode counts share their common modes' knowns), in
/// Initialization Mode: the initial unknowns' values. `clamped`: the plant's hub held (its
/// reaction torque is zero otherwise).
fn initial_values(iface: &'static Fmi3Interface, n: u64, clamped: bool) -> Vec<(u32, Vec<f64>)> {
    let fmu = Fmu3::new(iface, Iface::ME);
    assert_eq!(fmu.set_n_modes(n), OK);
    let per_mode = |base: f64| -> Vec<f64> {
        (1..=n as usize)
            .map(|j| base * (1.0 + 0.37 * j as f64) / (j * j) as f64)
            .collect()
    };
    let known = |name: &str| {
        iface
            .by_name(name)
            .is_some_and(|v| matches!(v.causality, Fmi3Causality::Input | Fmi3Causality::Parameter))
    };
    for (name, base) in [
        ("theta_start", 0.3),
        ("theta_dot_start", 0.2),
        ("torque", 0.5),
        ("g", 9.81),
        ("theta", 0.4),
        ("theta_dot", -0.3),
        ("theta_ref_dot", 0.1),
        ("theta_ref_ddot", 0.05),
    ] {
        if known(name) {
            assert_eq!(fmu.set(name, &[base]), OK, "{name}: {:?}", fmu.messages());
        }
    }
    for (name, base) in [
        ("delta_start", 2e-3),
        ("delta_dot_start", 3e-2),
        ("zeta", 0.02),
        ("delta", 1e-3),
        ("delta_dot", -2e-2),
    ] {
        if known(name) {
            assert_eq!(
                fmu.set(name, &per_mode(base)),
                OK,
                "{name}: {:?}",
                fmu.messages()
            );
        }
    }
    let stiff = fmu.vr("geometric_stiffening");
    assert_eq!(x::fmi3SetBoolean(fmu.c, &stiff, 1, &1, 1), OK);
    if clamped {
        let hub = fmu.vr("hub_clamped");
        assert_eq!(x::fmi3SetBoolean(fmu.c, &hub, 1, &1, 1), OK);
    }
    assert_eq!(fmu.enter_init(), OK, "{:?}", fmu.messages());
    let values = iface
        .initial_unknowns
        .iter()
        .map(|&vr| {
            let v = iface.variables.iter().find(|v| v.vr == vr).unwrap();
            assert_eq!(v.ty, Fmi3Type::Float64);
            (vr, fmu.get(v.name))
        })
        .collect();
    fmu.free();
    values
}

#[test]
fn the_initial_unknowns_said_to_depend_on_n_modes_are_those_whose_values_change_with_it() {
    for iface in ALL {
        let mut changed: BTreeSet<u32> = BTreeSet::new();
        let clamped = match iface.by_name("hub_clamped") {
            Some(_) => vec![false, true],
            None => vec![false],
        };
        for (n, clamped) in (1..8u64).flat_map(|n| clamped.iter().map(move |&c| (n, c))) {
            let (a, b) = (
                initial_values(iface, n, clamped),
                initial_values(iface, n + 1, clamped),
            );
            for ((vr, a), (_, b)) in a.iter().zip(&b) {
                // The elements both mode counts have.
                for (e, (x, y)) in a.iter().zip(b).enumerate() {
                    let d = (x - y).abs() / x.abs().max(y.abs()).max(1e-300);
                    if iface.n_modes_dependents.contains(vr) {
                        if d > 1e-9 {
                            changed.insert(*vr);
                        }
                    } else {
                        assert!(
                            d <= 1e-13,
                            "{} {vr}[{e}] is said not to depend on n_modes: {x} at {n} modes, {y} at {}",
                            iface.model_identifier,
                            n + 1
                        );
                    }
                }
            }
        }
        let said: BTreeSet<u32> = iface.n_modes_dependents.iter().copied().collect();
        assert!(!said.is_empty());
        assert_eq!(changed, said, "{}", iface.model_identifier);
    }
}
