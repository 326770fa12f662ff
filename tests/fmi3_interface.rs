//! The FMI 3.0 FMUs against their FMI 2.0 source: value references that do not drift (a scalar
//! keeps its FMI 2.0 one, an array the one of its first member), the packaged XML against the
//! table the layer reads, and the same trajectories as the FMI 2.0 FMU of the same N (same model,
//! same stepper: equal to the last bit) for 1 to 8 modes.

use flexarm_fmu::test_kit::{fmi2, fmi3};

use flexarm_fmu::blocks::with_modes;
use flexarm_fmu::fmi3::interface::{
    Fmi3Interface, Fmi3Type, ALL, ARM_CONTROLLER_FMI3, FLEXIBLE_ARM_FMI3,
};
use flexarm_fmu::interface::{arm_controller, flexible_arm, BaseType, Interface, VarType};

fn template(iface: &Fmi3Interface) -> &'static Interface {
    match iface.model_identifier {
        "FlexibleArm" => &flexible_arm::INTERFACE,
        _ => &arm_controller::INTERFACE,
    }
}

#[test]
fn value_references_and_types_follow_the_fmi2_descriptions_for_every_n() {
    for iface in ALL {
        let t = template(iface);
        let mut covered = 0;
        for v in iface.variables {
            if v.name == "n_modes" {
                assert_eq!(v.ty, Fmi3Type::UInt64);
                assert!(
                    t.variables
                        .iter()
                        .all(|w| w.vr != v.vr || w.ty.base() == BaseType::Boolean),
                    "n_modes' reference is free"
                );
                continue;
            }
            let first = match v.pattern {
                Some(p) => p.replace('#', "1"),
                None => v.name.to_string(),
            };
            let w = t
                .by_name(&first)
                .unwrap_or_else(|| panic!("{first} in the FMI 2.0 template"));
            assert_eq!(v.vr, w.vr, "{}: the FMI 2.0 reference of {first}", v.name);
            let ty = match w.ty {
                VarType::Real => Fmi3Type::Float64,
                VarType::Integer | VarType::Enumeration => Fmi3Type::Int32,
                VarType::Boolean => Fmi3Type::Boolean,
                VarType::String => Fmi3Type::String,
            };
            assert_eq!(v.ty, ty, "{}", v.name);
            covered += match v.pattern {
                Some(_) => 2,
                None => 1,
            };
            // Every N-mode variant has exactly n members of each array.
            for n in 1..=8 {
                let variant = with_modes(n)
                    .unwrap()
                    .into_iter()
                    .find(|r| {
                        r.interface
                            .model_identifier
                            .starts_with(iface.model_identifier)
                    })
                    .unwrap()
                    .interface;
                let members = match v.pattern {
                    Some(p) => (1..=n + 1)
                        .filter(|j| variant.by_name(&p.replace('#', &j.to_string())).is_some())
                        .count(),
                    None => variant.by_name(v.name).map_or(0, |_| 1),
                };
                assert_eq!(
                    members,
                    if v.pattern.is_some() { n } else { 1 },
                    "{} with {n} modes",
                    v.name
                );
            }
        }
        assert_eq!(
            covered,
            t.variables.len(),
            "{}: every FMI 2.0 variable is in the FMI 3.0 FMU",
            iface.model_identifier
        );
    }
}

#[test]
fn the_packaged_xml_declares_the_variables_the_layer_serves() {
    for iface in ALL {
        let xml = iface.model_description;
        assert!(xml.contains("fmiVersion=\"3.0\""));
        assert!(xml.contains(&format!(
            "instantiationToken=\"{}\"",
            iface.instantiation_token
        )));
        let mut declared = Vec::new();
        for line in xml.lines().map(str::trim) {
            for ty in ["Float64", "Int32", "UInt64", "Boolean"] {
                if let Some(rest) = line.strip_prefix(&format!("<{ty} name=\"")) {
                    let name = &rest[..rest.find('"').unwrap()];
                    let vr: u32 = rest
                        .split("valueReference=\"")
                        .nth(1)
                        .unwrap()
                        .split('"')
                        .next()
                        .unwrap()
                        .parse()
                        .unwrap();
                    declared.push((name.replace("&quot;", "\""), vr, ty));
                }
            }
        }
        let table: Vec<(String, u32, &str)> = iface
            .variables
            .iter()
            .map(|v| (v.name.to_string(), v.vr, v.ty.name()))
            .collect();
        let mut sorted = declared.clone();
        sorted.sort();
        let mut t2 = table.clone();
        t2.sort();
        assert_eq!(sorted, t2, "{}", iface.model_identifier);
        // Every array's dimension is n_modes.
        let arrays = iface
            .variables
            .iter()
            .filter(|v| v.pattern.is_some())
            .count();
        assert_eq!(
            xml.matches(&format!(
                "<Dimension valueReference=\"{}\"/>",
                iface.n_modes_vr
            ))
            .count(),
            arrays
        );
        assert!(arrays >= 7);
    }
}

#[test]
fn fmi3_co_simulation_is_the_fmi2_fmu_of_the_same_n_to_the_last_bit() {
    use fmi2::Fmu;
    use fmi3::{Fmu3, Iface, OK};
    for n in 1..=8usize {
        let [plant2, _] = with_modes(n).unwrap();
        let fmu2 = Fmu::instantiate(plant2.interface.guid).unwrap();
        let fmu3 = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
        assert_eq!(fmu3.set_n_modes(n as u64), OK);
        fmu2.initialize();
        fmu3.initialize();
        let torque2 = plant2.interface.by_name("torque").unwrap().vr;
        let h = 2e-3;
        for i in 0..250 {
            let t = i as f64 * h;
            let torque = 0.6 * (3.0 * t).sin();
            assert_eq!(fmu2.set_real(torque2, torque), 0);
            assert_eq!(fmu3.set("torque", &[torque]), OK);
            assert_eq!(fmu2.step(t, h), 0);
            assert_eq!(fmu3.step(t, h), OK);
        }
        for (head, name) in [
            ("theta", "theta"),
            ("theta_dot", "theta_dot"),
            ("delta", "delta"),
            ("delta_dot", "delta_dot"),
            ("tip_y", "tip_y"),
        ] {
            let values3 = fmu3.get(name);
            let array = FLEXIBLE_ARM_FMI3.by_name(name).unwrap().pattern.is_some();
            let values2: Vec<f64> = match (array, values3.len()) {
                (false, _) => vec![fmu2.get_real(plant2.interface.by_name(head).unwrap().vr)],
                (true, m) => (1..=m)
                    .map(|j| {
                        fmu2.get_real(
                            plant2
                                .interface
                                .by_name(&format!("{head}[{j}]"))
                                .unwrap()
                                .vr,
                        )
                    })
                    .collect(),
            };
            assert_eq!(values3, values2, "{name} with {n} modes");
        }
        assert!(fmu3.get("theta")[0].abs() > 1e-3, "the arm moved");
    }
    // The controller's torque: the same law.
    for n in [1usize, 3, 8] {
        let [_, c2] = with_modes(n).unwrap();
        let fmu2 = Fmu::instantiate(c2.interface.guid).unwrap();
        let fmu3 = Fmu3::new(&ARM_CONTROLLER_FMI3, Iface::CS);
        assert_eq!(fmu3.set_n_modes(n as u64), OK);
        fmu2.initialize();
        fmu3.initialize();
        let deltas: Vec<f64> = (0..n).map(|j| 1e-3 / (j + 1) as f64).collect();
        assert_eq!(fmu3.set("delta", &deltas), OK);
        for (j, d) in deltas.iter().enumerate() {
            assert_eq!(
                fmu2.set_real(
                    c2.interface
                        .by_name(&format!("delta[{}]", j + 1))
                        .unwrap()
                        .vr,
                    *d
                ),
                0
            );
        }
        assert_eq!(
            fmu3.get("torque"),
            [fmu2.get_real(c2.interface.by_name("torque").unwrap().vr)]
        );
    }
}
