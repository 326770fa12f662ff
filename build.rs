//! Pre-compile generation: each `modelDescription/<Model>.xml` is the one source of that FMU's
//! interface. This script
//!   - computes the GUID from the file's text (any change to the interface changes it),
//!   - checks ModelStructure against ModelVariables (every output listed, the continuous states
//!     and their derivatives, dependencies only on inputs and states, InitialUnknowns complete
//!     with dependencies only on their knowns),
//!   - writes `$OUT_DIR/<Model>.xml` (the packaged modelDescription, GUID filled in) and
//!     `$OUT_DIR/interfaces.rs` (value references, the variable table, the GUID) for the crate.
//!
//! It cannot package the cdylib (that is built after it runs): `cargo run --bin package` does.

use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;
use std::collections::{BTreeSet, HashMap};
use std::fmt::Write as _;
use std::path::Path;

#[path = "modelDescription/modes.rs"]
mod modes;

#[path = "modelDescription/fmi3.rs"]
mod fmi3;

const GUID_PLACEHOLDER: &str = "@GUID@";

#[derive(Debug, Default)]
struct Var {
    name: String,
    vr: u32,
    causality: String,
    variability: String,
    initial: String,
    ty: String,
    start: Option<String>,
    /// Index (1-based) of the state this variable is the derivative of.
    derivative: Option<usize>,
    nominal: Option<String>,
}

#[derive(Debug, Default)]
struct Description {
    model_identifier: String,
    me_identifier: String,
    tolerance: Option<String>,
    log_categories: Vec<String>,
    vars: Vec<Var>,
    outputs: Vec<(usize, Option<String>)>,
    derivatives: Vec<(usize, Option<String>)>,
    initial_unknowns: Vec<(usize, Option<String>)>,
}

fn attrs(e: &BytesStart) -> HashMap<String, String> {
    e.attributes()
        .map(|a| {
            let a = a.expect("well-formed attribute");
            (
                String::from_utf8_lossy(a.key.as_ref()).into_owned(),
                a.unescape_value().expect("attribute value").into_owned(),
            )
        })
        .collect()
}

fn parse(text: &str) -> Description {
    let mut reader = Reader::from_str(text);
    let mut d = Description::default();
    let mut section = String::new();
    loop {
        match reader.read_event().expect("well-formed XML") {
            Event::Eof => break,
            Event::Start(e) | Event::Empty(e) => {
                let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                let a = attrs(&e);
                match tag.as_str() {
                    "CoSimulation" => d.model_identifier = a["modelIdentifier"].clone(),
                    "ModelExchange" => d.me_identifier = a["modelIdentifier"].clone(),
                    "DefaultExperiment" => d.tolerance = a.get("tolerance").cloned(),
                    "Category" => d.log_categories.push(a["name"].clone()),
                    "Outputs" | "InitialUnknowns" | "Derivatives" => section = tag.clone(),
                    "ScalarVariable" => {
                        let causality = a.get("causality").cloned().unwrap_or("local".into());
                        let variability =
                            a.get("variability").cloned().unwrap_or("continuous".into());
                        let initial = a
                            .get("initial")
                            .cloned()
                            .unwrap_or_else(|| default_initial(&causality, &variability));
                        d.vars.push(Var {
                            name: a["name"].clone(),
                            vr: a["valueReference"]
                                .parse()
                                .expect("valueReference is an integer"),
                            causality,
                            variability,
                            initial,
                            ..Var::default()
                        });
                    }
                    "Real" | "Integer" | "Enumeration" | "Boolean" | "String"
                        if !d.vars.is_empty() && section.is_empty() =>
                    {
                        let v = d.vars.last_mut().unwrap();
                        if v.ty.is_empty() {
                            v.ty = tag.clone();
                            v.start = a.get("start").cloned();
                            v.nominal = a.get("nominal").cloned();
                            v.derivative = a
                                .get("derivative")
                                .map(|i| i.parse().expect("derivative is an index"));
                        }
                    }
                    "Unknown" => {
                        let index: usize = a["index"].parse().expect("index is an integer");
                        match section.as_str() {
                            "Outputs" => d.outputs.push((index, a.get("dependencies").cloned())),
                            "Derivatives" => {
                                d.derivatives.push((index, a.get("dependencies").cloned()))
                            }
                            "InitialUnknowns" => d
                                .initial_unknowns
                                .push((index, a.get("dependencies").cloned())),
                            _ => panic!("Unknown in unsupported section {section}"),
                        }
                    }
                    _ => {}
                }
            }
            _ => {}
        }
    }
    d
}

/// FMI 2.0 section 2.2.7: the initial attribute implied when it is not given.
fn default_initial(causality: &str, variability: &str) -> String {
    match (causality, variability) {
        (_, "constant") => "exact",
        ("parameter", _) => "exact",
        ("calculatedParameter", _) | ("output", _) | ("local", _) => "calculated",
        _ => "none",
    }
    .into()
}

fn check(model: &str, d: &Description) {
    let fail = |msg: String| -> ! { panic!("modelDescription/{model}.xml: {msg}") };
    let mut names = BTreeSet::new();
    let mut refs = BTreeSet::new();
    for v in &d.vars {
        if v.ty.is_empty() {
            fail(format!("variable {} has no type element", v.name));
        }
        if !names.insert(v.name.clone()) {
            fail(format!("variable name {} is used twice", v.name));
        }
        let base = if v.ty == "Enumeration" {
            "Integer"
        } else {
            v.ty.as_str()
        };
        if !refs.insert((base.to_string(), v.vr)) {
            fail(format!(
                "value reference {} of type {base} is used twice",
                v.vr
            ));
        }
        let needs_start = v.causality == "input" || v.initial == "exact" || v.initial == "approx";
        if needs_start != v.start.is_some() {
            fail(format!("variable {}: start must be given exactly when it is an input or initial is exact/approx", v.name));
        }
    }
    let outputs: BTreeSet<usize> = d
        .vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == "output")
        .map(|(i, _)| i + 1)
        .collect();
    let listed: BTreeSet<usize> = d.outputs.iter().map(|(i, _)| *i).collect();
    if outputs != listed || listed.len() != d.outputs.len() {
        fail(format!(
            "ModelStructure/Outputs lists {listed:?}, the outputs are {outputs:?}"
        ));
    }
    // The continuous states: the variables the Derivatives' `derivative` attributes name.
    let mut states = BTreeSet::new();
    for (index, _) in &d.derivatives {
        let v = d
            .vars
            .get(index - 1)
            .unwrap_or_else(|| fail(format!("Derivatives lists {index}, no such variable")));
        let Some(state) = v.derivative else {
            fail(format!(
                "Derivatives lists {} ({index}), which has no derivative attribute",
                v.name
            ));
        };
        let s = d.vars.get(state - 1).unwrap_or_else(|| {
            fail(format!(
                "{} is the derivative of {state}, no such variable",
                v.name
            ))
        });
        if v.ty != "Real"
            || s.ty != "Real"
            || s.variability != "continuous"
            || v.variability != "continuous"
        {
            fail(format!(
                "{} and its state {} must be continuous Reals",
                v.name, s.name
            ));
        }
        if !states.insert(state) {
            fail(format!("state {} has two derivatives", s.name));
        }
    }
    let declared: BTreeSet<usize> = d
        .vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.derivative.is_some())
        .map(|(i, _)| i + 1)
        .collect();
    let listed: BTreeSet<usize> = d.derivatives.iter().map(|(i, _)| *i).collect();
    if declared != listed {
        fail(format!("ModelStructure/Derivatives lists {listed:?}, the variables with a derivative attribute are {declared:?}"));
    }
    // Knowns of Outputs and Derivatives (2.2.8): inputs and continuous states.
    for (index, deps) in d.outputs.iter().chain(&d.derivatives) {
        let Some(deps) = deps else {
            fail(format!("unknown {index} needs its exact dependencies"));
        };
        for dep in deps.split_whitespace() {
            let i: usize = dep.parse().expect("dependency index");
            let input = d.vars.get(i - 1).map(|v| v.causality.as_str()) == Some("input");
            if !(input || states.contains(&i)) {
                fail(format!(
                    "unknown {index} depends on {i}, which is neither an input nor a state"
                ));
            }
        }
    }
    // Knowns of InitialUnknowns (2.2.8): the inputs, the variables with initial = "exact" (the
    // parameters) and the independent variable. Without the attribute an importer must assume
    // every known, which OMSimulator and PyFMI read as an algebraic loop through the inputs.
    for (index, deps) in &d.initial_unknowns {
        let Some(deps) = deps else {
            fail(format!(
                "initial unknown {index} needs its exact dependencies"
            ));
        };
        for dep in deps.split_whitespace() {
            let i: usize = dep.parse().expect("dependency index");
            let known = d.vars.get(i - 1).is_some_and(|v| {
                v.causality == "input" || v.causality == "independent" || v.initial == "exact"
            });
            if !known {
                fail(format!(
                    "initial unknown {index} depends on {i}, which is not an input, an exact variable or the independent variable"
                ));
            }
        }
    }
    let expected: BTreeSet<usize> = d
        .vars
        .iter()
        .enumerate()
        .filter(|(i, v)| {
            let state_or_derivative = states.contains(&(i + 1)) || v.derivative.is_some();
            ((v.causality == "output" || state_or_derivative) && v.initial != "exact")
                || v.causality == "calculatedParameter"
        })
        .map(|(i, _)| i + 1)
        .collect();
    // 2.2.8: each ModelStructure list in ascending index order, without duplicates.
    let lists = [
        (
            "Outputs",
            d.outputs.iter().map(|(i, _)| *i).collect::<Vec<_>>(),
        ),
        (
            "Derivatives",
            d.derivatives.iter().map(|(i, _)| *i).collect(),
        ),
        (
            "InitialUnknowns",
            d.initial_unknowns.iter().map(|(i, _)| *i).collect(),
        ),
    ];
    for (name, list) in lists {
        if list.windows(2).any(|w| w[0] >= w[1]) {
            fail(format!(
                "ModelStructure/{name} must list indices ascending, once each: {list:?}"
            ));
        }
    }
    let initial: BTreeSet<usize> = d.initial_unknowns.iter().map(|(i, _)| *i).collect();
    if expected != initial {
        fail(format!(
            "ModelStructure/InitialUnknowns lists {initial:?}, FMI 2.0 requires {expected:?}"
        ));
    }
}

/// 128 bits of two FNV-1a hashes with different offsets, formatted as a GUID.
fn guid_of(text: &str) -> String {
    let fnv = |offset: u64| {
        text.bytes().fold(offset, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
        })
    };
    let (a, b) = (fnv(0xcbf2_9ce4_8422_2325), fnv(0x6c62_272e_07bb_0142));
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

fn ident(name: &str) -> String {
    name.replace(['[', '.', '('], "_")
        .replace([']', ')'], "")
        .to_uppercase()
}

fn snake(model: &str) -> String {
    let mut s = String::new();
    for (i, c) in model.chars().enumerate() {
        if c.is_uppercase() && i > 0 {
            s.push('_');
        }
        s.push(c.to_ascii_lowercase());
    }
    s
}

fn variant(kind: &str, value: &str) -> String {
    let mut c = value.chars();
    let head: String = c
        .next()
        .map(|h| h.to_uppercase().collect())
        .unwrap_or_default();
    format!("{kind}::{head}{}", c.as_str())
}

/// Checks one description, writes it (GUID filled in) to OUT_DIR and its Rust module to `rust`.
fn emit(model: &str, text: &str, out_dir: &str, rust: &mut String) {
    let d = parse(text);
    assert_eq!(
        d.model_identifier, model,
        "{model}.xml: modelIdentifier must match the file name"
    );
    assert_eq!(
        d.me_identifier, model,
        "{model}.xml: the ModelExchange modelIdentifier must be the CoSimulation one (one binary)"
    );
    check(model, &d);
    let guid = guid_of(text);
    std::fs::write(
        Path::new(&out_dir).join(format!("{model}.xml")),
        text.replace(GUID_PLACEHOLDER, &guid),
    )
    .unwrap();

    let m = snake(model);
    writeln!(
        rust,
        "\n/// The interface of {model}, from modelDescription/{model}.xml.\npub mod {m} {{"
    )
    .unwrap();
    writeln!(rust, "    use crate::interface::*;").unwrap();
    writeln!(
        rust,
        "    /// Value references, named after the variables.\n    pub mod vr {{"
    )
    .unwrap();
    for v in &d.vars {
        writeln!(
            rust,
            "        /// `{}` ({}).\n        pub const {}: u32 = {};",
            v.name,
            v.ty,
            ident(&v.name),
            v.vr
        )
        .unwrap();
    }
    writeln!(rust, "    }}").unwrap();
    writeln!(
        rust,
        "    #[allow(clippy::approx_constant)] // start values keep the XML digits (pi/2)\n    pub static VARIABLES: [Variable; {}] = [",
        d.vars.len()
    )
    .unwrap();
    for v in &d.vars {
        let start = match (&v.start, v.ty.as_str()) {
            (None, _) => "None".to_string(),
            (Some(s), "String") => format!("Some(Start::String({s:?}))"),
            (Some(s), "Boolean") => format!(
                "Some(Start::Number({}.0))",
                if s == "true" || s == "1" { 1 } else { 0 }
            ),
            (Some(s), _) => format!(
                "Some(Start::Number({:?}))",
                s.parse::<f64>().expect("numeric start")
            ),
        };
        writeln!(
            rust,
            "        Variable {{ name: {:?}, vr: {}, ty: VarType::{}, causality: {}, variability: {}, initial: {}, start: {start} }},",
            v.name,
            v.vr,
            v.ty,
            variant("Causality", &v.causality),
            variant("Variability", &v.variability),
            variant("Initial", &v.initial),
        )
        .unwrap();
    }
    writeln!(rust, "    ];").unwrap();
    let unknowns: Vec<String> = d
        .initial_unknowns
        .iter()
        .map(|(i, _)| d.vars[i - 1].vr.to_string())
        .collect();
    writeln!(
        rust,
        "    pub static INITIAL_UNKNOWNS: [u32; {}] = [{}];",
        unknowns.len(),
        unknowns.join(", ")
    )
    .unwrap();
    let vr_of = |i: &usize| d.vars[i - 1].vr;
    let list = |xs: &[u32]| {
        xs.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let derivatives: Vec<u32> = d.derivatives.iter().map(|(i, _)| vr_of(i)).collect();
    let states: Vec<u32> = d
        .derivatives
        .iter()
        .map(|(i, _)| d.vars[d.vars[i - 1].derivative.unwrap() - 1].vr)
        .collect();
    let nominals: Vec<String> = d
        .derivatives
        .iter()
        .map(|(i, _)| {
            let s = &d.vars[d.vars[i - 1].derivative.unwrap() - 1];
            format!(
                "{:?}",
                s.nominal
                    .as_deref()
                    .unwrap_or("1")
                    .parse::<f64>()
                    .expect("nominal")
            )
        })
        .collect();
    let inputs: Vec<u32> = d
        .vars
        .iter()
        .filter(|v| v.causality == "input" && v.ty == "Real")
        .map(|v| v.vr)
        .collect();
    let modes = d.vars.iter().filter(|v| v.name.starts_with("a[")).count();
    writeln!(rust, "    /// Number of assumed modes (the `a[j]` parameters).\n    pub const MODES: usize = {modes};").unwrap();
    writeln!(
        rust,
        "    pub static STATES: [u32; {}] = [{}];",
        states.len(),
        list(&states)
    )
    .unwrap();
    writeln!(
        rust,
        "    pub static DERIVATIVES: [u32; {}] = [{}];",
        derivatives.len(),
        list(&derivatives)
    )
    .unwrap();
    writeln!(
        rust,
        "    pub static NOMINALS: [f64; {}] = [{}];",
        nominals.len(),
        nominals.join(", ")
    )
    .unwrap();
    writeln!(
        rust,
        "    pub static INPUTS: [u32; {}] = [{}];",
        inputs.len(),
        list(&inputs)
    )
    .unwrap();
    for (name, unknowns) in [
        ("OUTPUT_DEPENDENCIES", &d.outputs),
        ("DERIVATIVE_DEPENDENCIES", &d.derivatives),
    ] {
        let rows: Vec<String> = unknowns
            .iter()
            .map(|(i, deps)| {
                let known: Vec<u32> = deps
                    .as_deref()
                    .unwrap_or("")
                    .split_whitespace()
                    .map(|k| vr_of(&k.parse().unwrap()))
                    .collect();
                format!("({}, &[{}])", vr_of(i), list(&known))
            })
            .collect();
        writeln!(
            rust,
            "    pub static {name}: [(u32, &[u32]); {}] = [{}];",
            rows.len(),
            rows.join(", ")
        )
        .unwrap();
    }
    let cats: Vec<String> = d.log_categories.iter().map(|c| format!("{c:?}")).collect();
    writeln!(
        rust,
        "    pub static LOG_CATEGORIES: [&str; {}] = [{}];",
        cats.len(),
        cats.join(", ")
    )
    .unwrap();
    let tol = d
        .tolerance
        .as_deref()
        .unwrap_or("1e-6")
        .parse::<f64>()
        .unwrap();
    writeln!(
        rust,
        "    pub static INTERFACE: Interface = Interface {{\n        model_identifier: {model:?},\n        guid: {guid:?},\n        model_description: include_str!(concat!(env!(\"OUT_DIR\"), \"/{model}.xml\")),\n        variables: &VARIABLES,\n        initial_unknowns: &INITIAL_UNKNOWNS,\n        log_categories: &LOG_CATEGORIES,\n        default_tolerance: {tol:?},\n        states: &STATES,\n        derivatives: &DERIVATIVES,\n        nominals: &NOMINALS,\n        inputs: &INPUTS,\n        output_dependencies: &OUTPUT_DEPENDENCIES,\n        derivative_dependencies: &DERIVATIVE_DEPENDENCIES,\n        modes: MODES,\n    }};"
    )
    .unwrap();
    writeln!(rust, "}}").unwrap();
}

fn main() {
    let out_dir = std::env::var("OUT_DIR").unwrap();
    let dir = Path::new("modelDescription");
    println!("cargo:rerun-if-changed=modelDescription");
    let mut models: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "xml"))
        .collect();
    models.sort();
    let mut rust =
        String::from("// Generated by build.rs from modelDescription/*.xml. Do not edit.\n");
    let mut rust3 = rust.clone();
    std::fs::create_dir_all(Path::new(&out_dir).join("fmi3")).unwrap();
    for path in models {
        println!("cargo:rerun-if-changed={}", path.display());
        let model = path.file_stem().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            text.matches(GUID_PLACEHOLDER).count(),
            1,
            "{model}.xml needs guid=\"{GUID_PLACEHOLDER}\" once"
        );
        emit(&model, &text, &out_dir, &mut rust);
        let (xml3, _, table) = fmi3::emit(
            &model,
            &text,
            &format!("{}_FMI3", snake(&model).to_uppercase()),
        );
        std::fs::write(
            Path::new(&out_dir)
                .join("fmi3")
                .join(format!("{model}.xml")),
            xml3,
        )
        .unwrap();
        rust3.push_str(&table);
        let variants: Vec<String> = modes::COUNTS
            .map(|n| {
                let variant = format!("{model}_{n}modes");
                emit(
                    &variant,
                    &modes::expand(&model, &text, n),
                    &out_dir,
                    &mut rust,
                );
                format!("&{}::INTERFACE", snake(&variant))
            })
            .collect();
        writeln!(
            rust,
            "\n/// {model} with 1 to 8 modes (`{model}_<N>modes`), generated from modelDescription/{model}.xml.\npub static {}_MODES: [&Interface; {}] = [{}];",
            snake(&model).to_uppercase(),
            variants.len(),
            variants.join(", ")
        )
        .unwrap();
    }
    std::fs::write(Path::new(&out_dir).join("interfaces.rs"), rust).unwrap();
    std::fs::write(Path::new(&out_dir).join("fmi3_interfaces.rs"), rust3).unwrap();
}
