//! fmus/FlexibleArmSystem.ssp: plant and controller as one SSP 1.0 system, with the paper's four
//! cases as variants. Written from the two FMUs' interfaces, so the connectors, the connections
//! and the arm's parameter values follow the modelDescriptions.
//!
//! The layout gives the system one meaning in every engine (docs/engines.md):
//! - Each component has one ParameterBinding, so no importer has to choose among several (SSP
//!   applies bindings in order; libcosim applied the first, OMSimulator the last by file name).
//!   `SystemStructure.ssd` binds the default case, `Jh2_composite` (the FMUs' own defaults but
//!   for `model`).
//! - A case's values are split into one `.ssv` per component (`resources/<case>_plant.ssv`,
//!   `resources/<case>_controller.ssv`), each holding only names its component declares: the
//!   arm's parameters both FMUs declare, `J_h`, `law` where declared and `model` = 1 for both
//!   (the paper's equations: the FMUs' default is `full`, the system is the paper's study, and
//!   the controller designs on the plant's equations). Both sets carry the case's name, which
//!   ecos selects a set by.
//! - Each case is a variant SSD at the archive's root (`<case>.ssd`, named
//!   `FlexibleArmSystem_<case>`; SSP 1.0, section 3) binding that case alone, with its
//!   communication step: libcosim loads it by path, OMSimulator activates it by name.
//! - OMSimulator's `org.openmodelica` annotation beside the standard content tells it the
//!   system is a co-simulation (weakly coupled) system; it refuses an SSD without it.
//! - Only connected variables and the plant's outputs are connectors: fmpy writes every declared
//!   input connector at every step, so a declared but unconnected `theta_ref` would become 0.

use flexarm_fmu::interface::{Causality, Interface, Start, VarType};
use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};
use zip::write::SimpleFileOptions;

pub const FILE_NAME: &str = "FlexibleArmSystem.ssp";
const SYSTEM: &str = "FlexibleArmSystem";
const PLANT: &str = "plant";
const CONTROLLER: &str = "controller";

/// One case of the paper's section 4: set name, J_h, law (1 computed torque, 2 composite), and the
/// communication step the study runs it at (a third of its stability bound or less).
struct Case {
    name: &'static str,
    j_h: f64,
    law: i32,
    step: f64,
}

/// `model` in every case, for plant and controller: 1 = paper, the equations the paper's numbers come from (the
/// FMU's own default is 2 = full, docs/FlexibleArm.html).
const PAPER_MODEL: i32 = 1;

/// The first is the default (libcosim applies it when none is chosen): the FMUs' own defaults
/// but for `model` (`PAPER_MODEL`).
const CASES: [Case; 4] = [
    Case {
        name: "Jh2_composite",
        j_h: 2.0,
        law: 2,
        step: 1e-3,
    },
    Case {
        name: "Jh2_computed_torque",
        j_h: 2.0,
        law: 1,
        step: 1e-3,
    },
    Case {
        name: "Jh0_computed_torque",
        j_h: 0.0,
        law: 1,
        step: 2e-4,
    },
    Case {
        name: "Jh0_composite",
        j_h: 0.0,
        law: 2,
        step: 2e-6,
    },
];

const SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
const SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
const OSP: &str = "http://opensimulationplatform.com/SSP/OSPAnnotations";

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn names(interface: &Interface, causality: Causality) -> Vec<&'static str> {
    let of = |v: &&flexarm_fmu::interface::Variable| v.causality == causality;
    interface
        .variables
        .iter()
        .filter(of)
        .map(|v| v.name)
        .collect()
}

/// The arm's parameters: declared by both FMUs, with the plant's start value, which must be the
/// controller's too (else the FMUs disagree on the default arm and no set can fix it silently).
fn shared_parameters(
    plant: &Interface,
    controller: &Interface,
) -> Result<Vec<(&'static str, VarType, f64)>, String> {
    let mut shared = Vec::new();
    for p in plant
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        let Some(c) = controller
            .variables
            .iter()
            .find(|v| v.name == p.name && v.causality == Causality::Parameter)
        else {
            continue;
        };
        match (p.ty, p.start, c.start) {
            (ty, Some(Start::Number(a)), Some(Start::Number(b))) if a == b && ty == c.ty => {
                shared.push((p.name, ty, a))
            }
            _ => {
                return Err(format!(
                    "parameter {} differs between plant and controller",
                    p.name
                ))
            }
        }
    }
    Ok(shared)
}

/// The values of `case` a component with interface `interface` declares, as one `.ssv` named
/// after the case: the arm's parameters both FMUs declare, `J_h`, `law` and `model` where the
/// component has them. A set never holds a name its component lacks, so no importer meets one.
fn parameter_set(case: &Case, interface: &Interface, shared: &[(&str, VarType, f64)]) -> String {
    // `model` is the case's (below), not the FMUs' default.
    let mut values: Vec<(&str, f64)> = shared
        .iter()
        .filter(|p| p.0 != "model")
        .map(|&(name, _, default)| (name, if name == "J_h" { case.j_h } else { default }))
        .collect();
    values.push(("law", f64::from(case.law)));
    values.push(("model", f64::from(PAPER_MODEL)));
    let mut s = format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="{SSV}" version="1.0" name="{}">
  <ssv:Parameters>
"#,
        case.name
    );
    for (name, value) in values {
        let Some(v) = interface
            .variables
            .iter()
            .find(|v| v.name == name && v.causality == Causality::Parameter)
        else {
            continue;
        };
        let typed = match v.ty {
            VarType::Integer | VarType::Enumeration => format!(r#"<ssv:Integer value="{value}"/>"#),
            VarType::Boolean => format!(r#"<ssv:Boolean value="{}"/>"#, value != 0.0),
            _ => format!(r#"<ssv:Real value="{value:?}"/>"#),
        };
        let name = xml_escape(name);
        let _ = writeln!(
            s,
            r#"    <ssv:Parameter name="{name}">{typed}</ssv:Parameter>"#
        );
    }
    s.push_str("  </ssv:Parameters>\n</ssv:ParameterSet>\n");
    s
}

/// The file of the parameter set of `case` for component `component`. Flat in `resources/`:
/// OMSimulator copies a variant's resources by file name alone.
fn set_file(case: &Case, component: &str) -> String {
    format!("resources/{}_{component}.ssv", case.name)
}

struct Component<'a> {
    name: &'a str,
    interface: &'a Interface,
    connectors: Vec<(&'static str, &'static str)>,
}

/// The tolerance OMSimulator passes to fmi2SetupExperiment (it passes 0, which the FMUs refuse,
/// when the annotation gives none): the plant's default experiment's.
const TOLERANCE: f64 = 1e-6;
const OMS: &str =
    "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd";

/// The system description `name` of `case`: each component bound to that case's set alone,
/// run at the case's communication step.
fn system_structure(
    name: &str,
    components: &[Component],
    connections: &[(&str, &str, &str, &str)],
    case: &Case,
) -> String {
    let step = case.step;
    let mut s = format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="{SSC}" xmlns:ssd="{SSD}" xmlns:osp="{OSP}"
    xmlns:oms="{OMS}" name="{name}" version="1.0">
  <ssd:System name="{SYSTEM}"
      description="One-link flexible arm (FlexibleArm) under ArmController, connected by name; the paper's case {}">
    <ssd:Elements>
"#,
        case.name
    );
    for c in components {
        let (name, id) = (c.name, c.interface.model_identifier);
        let _ = writeln!(
            s,
            r#"      <ssd:Component name="{name}" source="resources/{id}.fmu">"#
        );
        s.push_str("        <ssd:Connectors>\n");
        for &(name, kind) in &c.connectors {
            let name = xml_escape(name);
            let _ = writeln!(
                s,
                r#"          <ssd:Connector name="{name}" kind="{kind}"><ssc:Real/></ssd:Connector>"#
            );
        }
        let _ = write!(
            s,
            r#"        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="{}"/>
        </ssd:ParameterBindings>
      </ssd:Component>
"#,
            set_file(case, c.name)
        );
    }
    s.push_str("    </ssd:Elements>\n    <ssd:Connections>\n");
    for (from, output, to, input) in connections {
        let (output, input) = (xml_escape(output), xml_escape(input));
        let _ = writeln!(
            s,
            r#"      <ssd:Connection startElement="{from}" startConnector="{output}"
          endElement="{to}" endConnector="{input}"/>"#
        );
    }
    // OMSimulator learns a system's kind (here weakly coupled: a co-simulation master) only
    // from its own annotation and refuses a system without it; libcosim takes its fixed step
    // from its annotation when the caller gives none.
    let _ = write!(
        s,
        r#"    </ssd:Connections>
    <ssd:Annotations>
      <ssc:Annotation type="org.openmodelica">
        <oms:Annotations>
          <oms:SimulationInformation>
            <oms:FixedStepMaster description="oms-ma" stepSize="{step:?}"
                relativeTolerance="{TOLERANCE:?}" absoluteTolerance="{TOLERANCE:?}"/>
          </oms:SimulationInformation>
        </oms:Annotations>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="5">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{step:?}"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"#
    );
    s
}

/// Writes `out_dir/FlexibleArmSystem.ssp` around the packaged `plant_fmu` and `controller_fmu`.
pub fn write(
    out_dir: &Path,
    plant: (&Interface, &Path),
    controller: (&Interface, &Path),
) -> Result<PathBuf, String> {
    let shared = shared_parameters(plant.0, controller.0)?;
    // Connected by name: a plant output feeds the controller input of the same name, and back.
    let (plant_inputs, plant_outputs) = (
        names(plant.0, Causality::Input),
        names(plant.0, Causality::Output),
    );
    let (controller_inputs, controller_outputs) = (
        names(controller.0, Causality::Input),
        names(controller.0, Causality::Output),
    );
    let measured: Vec<_> = plant_outputs
        .iter()
        .copied()
        .filter(|n| controller_inputs.contains(n))
        .collect();
    let actuated: Vec<_> = controller_outputs
        .iter()
        .copied()
        .filter(|n| plant_inputs.contains(n))
        .collect();
    if measured.is_empty() || actuated.is_empty() {
        return Err("plant and controller share no variable names".into());
    }
    let mut plant_connectors: Vec<_> = actuated.iter().map(|&n| (n, "input")).collect();
    plant_connectors.extend(plant_outputs.iter().map(|&n| (n, "output")));
    let mut controller_connectors: Vec<_> = measured.iter().map(|&n| (n, "input")).collect();
    controller_connectors.extend(controller_outputs.iter().map(|&n| (n, "output")));
    let components = [
        Component {
            name: PLANT,
            interface: plant.0,
            connectors: plant_connectors,
        },
        Component {
            name: CONTROLLER,
            interface: controller.0,
            connectors: controller_connectors,
        },
    ];
    // Plant to controller first: an importer that transfers in this order hands the plant a
    // torque computed from its newest outputs.
    let mut connections: Vec<_> = measured
        .iter()
        .map(|&n| (PLANT, n, CONTROLLER, n))
        .collect();
    connections.extend(actuated.iter().map(|&n| (CONTROLLER, n, PLANT, n)));

    let mut entries: Vec<(String, Vec<u8>)> = Vec::new();
    let default = &CASES[0];
    entries.push((
        "SystemStructure.ssd".into(),
        system_structure(SYSTEM, &components, &connections, default).into_bytes(),
    ));
    for case in &CASES {
        // SSP 1.0 (section 3): a variant beside the default, presented by this name.
        let variant = format!("{SYSTEM}_{}", case.name);
        entries.push((
            format!("{}.ssd", case.name),
            system_structure(&variant, &components, &connections, case).into_bytes(),
        ));
        for c in &components {
            entries.push((
                set_file(case, c.name),
                parameter_set(case, c.interface, &shared).into_bytes(),
            ));
        }
    }
    for (interface, fmu) in [plant, controller] {
        let bytes = std::fs::read(fmu).map_err(|e| format!("{}: {e}", fmu.display()))?;
        entries.push((
            format!("resources/{}.fmu", interface.model_identifier),
            bytes,
        ));
    }

    let path = out_dir.join(FILE_NAME);
    let file = std::fs::File::create(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), options)
            .map_err(|e| format!("{name}: {e}"))?;
        zip.write_all(&bytes).map_err(|e| format!("{name}: {e}"))?;
    }
    zip.finish()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}
