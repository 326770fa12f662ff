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

use description::Description;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::Path;

// The folder of the XML templates holds their reader and generators (modelDescription/mod.rs).
#[allow(non_snake_case)]
mod modelDescription;
use modelDescription::{description, fmi3, n_modes};

const GUID_PLACEHOLDER: &str = "@GUID@";

/// Checks a description against FMI 2.0's rules on ModelVariables and ModelStructure.
fn check(model: &str, d: &Description) {
    check_variables(model, d);
    check_outputs(model, d);
    let states = check_states(model, d);
    check_dependencies(model, d, &states);
    check_initial_unknowns(model, d, &states);
    check_list_order(model, d);
}

fn fail(model: &str, msg: String) -> ! {
    panic!("modelDescription/{model}.xml: {msg}")
}

/// Names and value references unique, a start value exactly where one is required.
fn check_variables(model: &str, d: &Description) {
    let mut names = BTreeSet::new();
    let mut refs = BTreeSet::new();
    for v in &d.vars {
        if !names.insert(v.name.clone()) {
            fail(model, format!("variable name {} is used twice", v.name));
        }
        let base = if v.ty == "Enumeration" {
            "Integer"
        } else {
            v.ty.as_str()
        };
        if !refs.insert((base.to_string(), v.vr)) {
            fail(
                model,
                format!("value reference {} of type {base} is used twice", v.vr),
            );
        }
        let needs_start = v.causality == "input" || v.initial == "exact" || v.initial == "approx";
        if needs_start != v.start.is_some() {
            fail(model, format!("variable {}: start must be given exactly when it is an input or initial is exact/approx", v.name));
        }
    }
}

/// ModelStructure/Outputs lists every output, once.
fn check_outputs(model: &str, d: &Description) {
    let outputs: BTreeSet<usize> = d
        .vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == "output")
        .map(|(i, _)| i + 1)
        .collect();
    let listed: BTreeSet<usize> = d.outputs.iter().map(|(i, _)| *i).collect();
    if outputs != listed || listed.len() != d.outputs.len() {
        fail(
            model,
            format!("ModelStructure/Outputs lists {listed:?}, the outputs are {outputs:?}"),
        );
    }
}

/// The continuous states (indices): the variables the Derivatives' `derivative` attributes name,
/// each a continuous Real with one derivative, and every such derivative listed.
fn check_states(model: &str, d: &Description) -> BTreeSet<usize> {
    let mut states = BTreeSet::new();
    for (index, _) in &d.derivatives {
        let v = d.vars.get(index - 1).unwrap_or_else(|| {
            fail(
                model,
                format!("Derivatives lists {index}, no such variable"),
            )
        });
        let Some(state) = v.derivative else {
            fail(
                model,
                format!(
                    "Derivatives lists {} ({index}), which has no derivative attribute",
                    v.name
                ),
            );
        };
        let s = d.vars.get(state - 1).unwrap_or_else(|| {
            fail(
                model,
                format!("{} is the derivative of {state}, no such variable", v.name),
            )
        });
        if v.ty != "Real"
            || s.ty != "Real"
            || s.variability != "continuous"
            || v.variability != "continuous"
        {
            fail(
                model,
                format!(
                    "{} and its state {} must be continuous Reals",
                    v.name, s.name
                ),
            );
        }
        if !states.insert(state) {
            fail(model, format!("state {} has two derivatives", s.name));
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
        fail(model, format!("ModelStructure/Derivatives lists {listed:?}, the variables with a derivative attribute are {declared:?}"));
    }
    states
}

/// Outputs and Derivatives with exact dependencies on their knowns (2.2.8): inputs and states.
fn check_dependencies(model: &str, d: &Description, states: &BTreeSet<usize>) {
    for (index, deps) in d.outputs.iter().chain(&d.derivatives) {
        let Some(deps) = deps else {
            fail(
                model,
                format!("unknown {index} needs its exact dependencies"),
            );
        };
        for dep in deps.split_whitespace() {
            let i: usize = dep.parse().expect("dependency index");
            let input = d.vars.get(i - 1).map(|v| v.causality.as_str()) == Some("input");
            if !(input || states.contains(&i)) {
                fail(
                    model,
                    format!(
                        "unknown {index} depends on {i}, which is neither an input nor a state"
                    ),
                );
            }
        }
    }
}

/// InitialUnknowns: the unknowns FMI 2.0 requires, each with exact dependencies on its knowns.
fn check_initial_unknowns(model: &str, d: &Description, states: &BTreeSet<usize>) {
    // Knowns of InitialUnknowns (2.2.8): the inputs, the variables with initial = "exact" (the
    // parameters) and the independent variable. Without the attribute an importer must assume
    // every known, which OMSimulator and PyFMI read as an algebraic loop through the inputs.
    for (index, deps) in &d.initial_unknowns {
        let Some(deps) = deps else {
            fail(
                model,
                format!("initial unknown {index} needs its exact dependencies"),
            );
        };
        for dep in deps.split_whitespace() {
            let i: usize = dep.parse().expect("dependency index");
            let known = d.vars.get(i - 1).is_some_and(|v| {
                v.causality == "input" || v.causality == "independent" || v.initial == "exact"
            });
            if !known {
                fail(model, format!(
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
    let initial: BTreeSet<usize> = d.initial_unknowns.iter().map(|(i, _)| *i).collect();
    if expected != initial {
        fail(
            model,
            format!(
                "ModelStructure/InitialUnknowns lists {initial:?}, FMI 2.0 requires {expected:?}"
            ),
        );
    }
}

/// 2.2.8: each ModelStructure list in ascending index order, without duplicates.
fn check_list_order(model: &str, d: &Description) {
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
            fail(
                model,
                format!("ModelStructure/{name} must list indices ascending, once each: {list:?}"),
            );
        }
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
    let d = description::parse(text);
    check_identifiers(model, &d);
    check(model, &d);
    let guid = guid_of(text);
    std::fs::write(
        Path::new(&out_dir).join(format!("{model}.xml")),
        text.replace(GUID_PLACEHOLDER, &guid),
    )
    .unwrap();
    rust.push_str(&rust_module(model, &d, &guid));
}

/// One binary serves both interfaces: the file, CoSimulation and ModelExchange name it alike.
fn check_identifiers(model: &str, d: &Description) {
    assert_eq!(
        d.model_identifier, model,
        "{model}.xml: modelIdentifier must match the file name"
    );
    assert_eq!(
        d.me_identifier, model,
        "{model}.xml: the ModelExchange modelIdentifier must be the CoSimulation one (one binary)"
    );
}

fn list<T: ToString>(xs: &[T]) -> String {
    xs.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// `pub static NAME: [ty; n] = [items];`
fn static_array<T: ToString>(name: &str, ty: &str, items: &[T]) -> String {
    format!(
        "    pub static {name}: [{ty}; {}] = [{}];\n",
        items.len(),
        list(items)
    )
}

/// The module `crate::interface::<model>`: value references, the variable table, the structure.
fn rust_module(model: &str, d: &Description, guid: &str) -> String {
    let m = snake(model);
    let mut r = format!(
        "\n/// The interface of {model}, from modelDescription/{model}.xml.\npub mod {m} {{\n    use crate::interface::*;\n"
    );
    r.push_str(&value_references(d));
    r.push_str(&variable_table(d));
    r.push_str(&structure_tables(d));
    r.push_str(&interface_static(model, d, guid));
    r.push_str("}\n");
    r
}

/// `vr::NAME` for every variable.
fn value_references(d: &Description) -> String {
    let mut r =
        String::from("    /// Value references, named after the variables.\n    pub mod vr {\n");
    for v in &d.vars {
        writeln!(
            r,
            "        /// `{}` ({}).\n        pub const {}: u32 = {};",
            v.name,
            v.ty,
            ident(&v.name),
            v.vr
        )
        .unwrap();
    }
    r.push_str("    }\n");
    r
}

/// A start value as the table's `Start`.
fn start_literal(v: &description::Var) -> String {
    match (&v.start, v.ty.as_str()) {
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
    }
}

/// `VARIABLES`: every variable with its type, causality, variability, initial and start.
fn variable_table(d: &Description) -> String {
    let mut r = format!(
        "    #[allow(clippy::approx_constant)] // start values keep the XML digits (pi/2)\n    pub static VARIABLES: [Variable; {}] = [\n",
        d.vars.len()
    );
    for v in &d.vars {
        writeln!(
            r,
            "        Variable {{ name: {:?}, vr: {}, ty: VarType::{}, causality: {}, variability: {}, initial: {}, start: {} }},",
            v.name,
            v.vr,
            v.ty,
            variant("Causality", &v.causality),
            variant("Variability", &v.variability),
            variant("Initial", &v.initial),
            start_literal(v),
        )
        .unwrap();
    }
    r.push_str("    ];\n");
    r
}

/// ModelStructure as value references: initial unknowns, states, derivatives, nominals, inputs,
/// the dependencies of outputs, derivatives and initial unknowns; the mode count and the log categories.
fn structure_tables(d: &Description) -> String {
    let vr_of = |i: &usize| d.vars[i - 1].vr;
    let state_of = |i: &usize| &d.vars[d.vars[i - 1].derivative.unwrap() - 1];
    let unknowns: Vec<u32> = d.initial_unknowns.iter().map(|(i, _)| vr_of(i)).collect();
    let derivatives: Vec<u32> = d.derivatives.iter().map(|(i, _)| vr_of(i)).collect();
    let states: Vec<u32> = d.derivatives.iter().map(|(i, _)| state_of(i).vr).collect();
    let nominals: Vec<String> = d
        .derivatives
        .iter()
        .map(|(i, _)| {
            let nominal = state_of(i).nominal.as_deref().unwrap_or("1");
            format!("{:?}", nominal.parse::<f64>().expect("nominal"))
        })
        .collect();
    let inputs: Vec<u32> = d
        .vars
        .iter()
        .filter(|v| v.causality == "input" && v.ty == "Real")
        .map(|v| v.vr)
        .collect();
    let modes = d.vars.iter().filter(|v| v.name.starts_with("a[")).count();
    let mut r = static_array("INITIAL_UNKNOWNS", "u32", &unknowns);
    writeln!(r, "    /// Number of assumed modes (the `a[j]` parameters).\n    pub const MODES: usize = {modes};").unwrap();
    r.push_str(&static_array("STATES", "u32", &states));
    r.push_str(&static_array("DERIVATIVES", "u32", &derivatives));
    r.push_str(&static_array("NOMINALS", "f64", &nominals));
    r.push_str(&static_array("INPUTS", "u32", &inputs));
    for (name, unknowns) in [
        ("OUTPUT_DEPENDENCIES", &d.outputs),
        ("DERIVATIVE_DEPENDENCIES", &d.derivatives),
        ("INITIAL_DEPENDENCIES", &d.initial_unknowns),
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
            r,
            "    pub static {name}: [(u32, &[u32]); {}] = [{}];",
            rows.len(),
            rows.join(", ")
        )
        .unwrap();
    }
    let cats: Vec<String> = d.log_categories.iter().map(|c| format!("{c:?}")).collect();
    r.push_str(&static_array("LOG_CATEGORIES", "&str", &cats));
    r
}

/// `INTERFACE`, the tables together with the identity of the FMU.
fn interface_static(model: &str, d: &Description, guid: &str) -> String {
    let tol = d.tolerance().unwrap_or("1e-6").parse::<f64>().unwrap();
    format!(
        "    pub static INTERFACE: Interface = Interface {{\n        model_identifier: {model:?},\n        guid: {guid:?},\n        model_description: include_str!(concat!(env!(\"OUT_DIR\"), \"/{model}.xml\")),\n        variables: &VARIABLES,\n        initial_unknowns: &INITIAL_UNKNOWNS,\n        log_categories: &LOG_CATEGORIES,\n        default_tolerance: {tol:?},\n        states: &STATES,\n        derivatives: &DERIVATIVES,\n        nominals: &NOMINALS,\n        inputs: &INPUTS,\n        output_dependencies: &OUTPUT_DEPENDENCIES,\n        derivative_dependencies: &DERIVATIVE_DEPENDENCIES,\n        initial_dependencies: &INITIAL_DEPENDENCIES,\n        modes: MODES,\n    }};\n"
    )
}

/// The template as build.rs reads it: the GUID placeholder once, and parsed without loss (what
/// is derived from the parsed form is derived from all of the file).
fn read_template(model: &str, path: &Path) -> (String, Description) {
    let text = std::fs::read_to_string(path).unwrap();
    assert_eq!(
        text.matches(GUID_PLACEHOLDER).count(),
        1,
        "{model}.xml needs guid=\"{GUID_PLACEHOLDER}\" once"
    );
    let d = description::parse(&text);
    let written = description::write(&d);
    if written != text {
        let line = text
            .lines()
            .zip(written.lines())
            .position(|(a, b)| a != b)
            .map_or(text.lines().count().min(written.lines().count()), |i| i);
        panic!(
            "{model}.xml, line {}: not in the layout build.rs writes back (one attribute a line in the head, each variable on two lines after its index comment, one Unknown a line): {:?}",
            line + 1,
            text.lines().nth(line)
        );
    }
    (text, d)
}

/// `$OUT_DIR/fmi3/<Model>.xml` and the FMI 3.0 table of `model`.
fn emit_fmi3(model: &str, d: &Description, out_dir: &str, rust3: &mut String) {
    let rust_name = format!("{}_FMI3", snake(model).to_uppercase());
    let (xml3, _, table) = fmi3::emit(model, d, &rust_name);
    let path = Path::new(out_dir).join("fmi3").join(format!("{model}.xml"));
    std::fs::write(path, xml3).unwrap();
    rust3.push_str(&table);
}

/// Each N-mode variant of `model` (`<Model>_<N>modes`), and the table of all of them.
fn emit_variants(model: &str, d: &Description, out_dir: &str, rust: &mut String) {
    let variants: Vec<String> = n_modes::COUNTS
        .map(|n| {
            let variant = format!("{model}_{n}modes");
            let text = description::write(&n_modes::expand(model, d, n));
            emit(&variant, &text, out_dir, rust);
            format!("&{}::INTERFACE", snake(&variant))
        })
        .collect();
    writeln!(
        rust,
        "\n/// {model} with 1 to 8 modes (`{model}_<N>modes`), generated from modelDescription/{model}.xml.\npub static {}_MODES: [&Interface; {}] = [{}];",
        snake(model).to_uppercase(),
        variants.len(),
        variants.join(", ")
    )
    .unwrap();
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
        let (text, d) = read_template(&model, &path);
        emit(&model, &text, &out_dir, &mut rust);
        emit_fmi3(&model, &d, &out_dir, &mut rust3);
        emit_variants(&model, &d, &out_dir, &mut rust);
    }
    std::fs::write(Path::new(&out_dir).join("interfaces.rs"), rust).unwrap();
    std::fs::write(Path::new(&out_dir).join("fmi3_interfaces.rs"), rust3).unwrap();
}
