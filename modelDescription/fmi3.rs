//! The FMI 3.0 description of each FMU, from the same hand-written FMI 2.0 template.
//!
//! `modelDescription/<Model>.xml` describes the two-mode FMI 2.0 FMU. FMI 3.0 sizes arrays by a
//! structural parameter, so one FMI 3.0 FMU covers every number of modes: each family of the
//! template (`delta[1]`, `delta[2]`; `der(delta_dot[1])`, ...; see `modes.rs`) becomes one Float64
//! array (`delta`, `der(delta_dot)`) whose `<Dimension>` is the structural parameter `n_modes`.
//! Value references do not drift: a scalar keeps its FMI 2.0 one, an array takes the one of its
//! first member. Real is Float64, Integer Int32, Boolean Boolean. ModelStructure is the
//! template's, each family's rows merged into its array's.
//!
//! `emit` writes `$OUT_DIR/fmi3/<Model>.xml` and the Rust table the FMI 3.0 layer reads.

use quick_xml::events::Event;
use quick_xml::Reader;
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;

/// The structural parameter every array's dimension refers to.
pub const N_MODES: &str = "n_modes";
/// Its value reference, above every other of both templates (build.rs checks it is free).
pub const N_MODES_VR: u32 = 900;
/// The values `n_modes` accepts, the same counts as the FMI 2.0 variants.
pub const N_MODES_RANGE: (usize, usize) = (1, 8);
pub const N_MODES_START: usize = 2;

const TOKEN_PLACEHOLDER: &str = "@TOKEN@";

#[derive(Debug, Clone)]
struct Scalar {
    attrs: Vec<(String, String)>,
    ty: String,
    ty_attrs: Vec<(String, String)>,
}

impl Scalar {
    fn get(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .chain(&self.ty_attrs)
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

#[derive(Debug, Default)]
struct Template {
    head: Vec<(String, String)>,
    units: String,
    categories: String,
    experiment: Vec<(String, String)>,
    vars: Vec<Scalar>,
}

fn attr_list(e: &quick_xml::events::BytesStart) -> Vec<(String, String)> {
    super::attrs(e).into_iter().collect()
}

fn section(text: &str, tag: &str) -> String {
    let open = format!("<{tag}>");
    let close = format!("</{tag}>");
    match (text.find(&open), text.find(&close)) {
        (Some(a), Some(b)) => text[a..b + close.len()].to_string(),
        _ => String::new(),
    }
}

fn read(text: &str) -> Template {
    let mut t = Template {
        units: section(text, "UnitDefinitions"),
        categories: section(text, "LogCategories"),
        ..Template::default()
    };
    let mut reader = Reader::from_str(text);
    let mut in_vars = false;
    loop {
        match reader.read_event().expect("well-formed XML") {
            Event::Eof => break,
            Event::Start(e) | Event::Empty(e) => {
                let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                match tag.as_str() {
                    "fmiModelDescription" => t.head = attr_list(&e),
                    "DefaultExperiment" => t.experiment = attr_list(&e),
                    "ModelVariables" => in_vars = true,
                    "ScalarVariable" => t.vars.push(Scalar {
                        attrs: attr_list(&e),
                        ty: String::new(),
                        ty_attrs: Vec::new(),
                    }),
                    "Real" | "Integer" | "Boolean" | "Enumeration" | "String" if in_vars => {
                        let v = t.vars.last_mut().expect("a ScalarVariable");
                        v.ty = tag;
                        v.ty_attrs = attr_list(&e);
                    }
                    _ => {}
                }
            }
            Event::End(e) if e.name().as_ref() == b"ModelVariables" => in_vars = false,
            _ => {}
        }
    }
    t
}

/// `("delta[#]", 2)` for `delta[2]`; the same rule as `modes.rs`.
fn family(name: &str) -> Option<(String, usize)> {
    let open = name.find('[')?;
    let close = open + name[open..].find(']')?;
    let j = name[open + 1..close].parse().ok()?;
    Some((format!("{}[#]{}", &name[..open], &name[close + 1..]), j))
}

/// One FMI 3.0 variable: a template scalar, or a family as an array.
struct Var3 {
    name: String,
    vr: u32,
    ty: &'static str,
    /// The template's members, in mode order (one for a scalar).
    members: Vec<usize>,
    /// The FMI 2.0 name with `#` for the mode index (arrays only).
    pattern: Option<String>,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Mode 1's description made the array's.
fn array_description(d: &str) -> String {
    let d = d
        .replace("First ", "")
        .replace("first ", "")
        .replace("_1", "_j")
        .replace("[1]", "[j]")
        .replace("mode 1", "mode j");
    let mut c = d.chars();
    let head: String = c
        .next()
        .map(|h| h.to_uppercase().collect())
        .unwrap_or_default();
    format!("{head}{}; one element per mode (n_modes)", c.as_str())
}

fn fmi3_type(ty: &str) -> &'static str {
    match ty {
        "Real" => "Float64",
        "Integer" | "Enumeration" => "Int32",
        "Boolean" => "Boolean",
        "String" => "String",
        other => panic!("no FMI 3.0 type for {other}"),
    }
}

/// (the modelDescription.xml text with the token filled in, the token, the Rust module).
pub fn emit(model: &str, template: &str, rust_name: &str) -> (String, String, String) {
    let t = read(template);
    let d = super::parse(template);
    // The FMI 3.0 variables, in the template's order, each family where its first member is.
    let mut vars: Vec<Var3> = Vec::new();
    let mut of_template: Vec<usize> = vec![usize::MAX; t.vars.len()];
    let mut families: HashMap<String, usize> = HashMap::new();
    for (i, v) in t.vars.iter().enumerate() {
        let name = v.get("name").expect("name");
        let vr: u32 = v.get("valueReference").unwrap().parse().unwrap();
        match family(name) {
            Some((pattern, j)) => {
                let k = *families.entry(pattern.clone()).or_insert_with(|| {
                    vars.push(Var3 {
                        name: pattern.replace("[#]", ""),
                        vr,
                        ty: fmi3_type(&v.ty),
                        members: Vec::new(),
                        pattern: Some(pattern.clone()),
                    });
                    vars.len() - 1
                });
                assert_eq!(
                    vars[k].members.len() + 1,
                    j,
                    "{model}.xml: {name}: family members in mode order"
                );
                vars[k].members.push(i);
                of_template[i] = k;
            }
            None => {
                vars.push(Var3 {
                    name: name.to_string(),
                    vr,
                    ty: fmi3_type(&v.ty),
                    members: vec![i],
                    pattern: None,
                });
                of_template[i] = vars.len() - 1;
            }
        }
    }
    assert!(
        vars.iter().all(|v| v.vr != N_MODES_VR),
        "{model}.xml: value reference {N_MODES_VR} is n_modes'"
    );
    let mut seen = BTreeMap::new();
    for v in &vars {
        if let Some(other) = seen.insert(v.vr, v.name.clone()) {
            panic!(
                "{model}.xml: FMI 3.0 value reference {} of both {other} and {}",
                v.vr, v.name
            );
        }
    }
    let head = |key: &str| -> String {
        t.head
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.clone())
            .unwrap_or_default()
    };

    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    writeln!(x, "<!-- Generated by build.rs from modelDescription/{model}.xml: FMI 3.0, arrays sized by the structural parameter n_modes. -->").unwrap();
    writeln!(x, "<fmiModelDescription\n  fmiVersion=\"3.0\"\n  modelName=\"{model}\"\n  instantiationToken=\"{TOKEN_PLACEHOLDER}\"").unwrap();
    let description = head("description").replace("two modes", "n_modes modes");
    for (key, value) in [
        ("description", description.as_str()),
        ("generationTool", &head("generationTool")),
        ("author", &head("author")),
        ("version", &head("version")),
        ("copyright", &head("copyright")),
        ("license", &head("license")),
    ] {
        writeln!(x, "  {key}=\"{}\"", esc(value)).unwrap();
    }
    x.push_str("  variableNamingConvention=\"structured\">\n\n");
    let common = "needsExecutionTool=\"false\"\n    canBeInstantiatedOnlyOncePerProcess=\"false\"\n    canGetAndSetFMUState=\"true\"\n    canSerializeFMUState=\"true\"\n    providesDirectionalDerivatives=\"true\"\n    providesAdjointDerivatives=\"true\"\n    providesPerElementDependencies=\"true\"";
    writeln!(x, "  <ModelExchange\n    modelIdentifier=\"{model}\"\n    {common}\n    needsCompletedIntegratorStep=\"false\"/>\n").unwrap();
    writeln!(x, "  <CoSimulation\n    modelIdentifier=\"{model}\"\n    {common}\n    canHandleVariableCommunicationStepSize=\"true\"\n    maxOutputDerivativeOrder=\"0\"\n    providesIntermediateUpdate=\"false\"\n    canReturnEarlyAfterIntermediateUpdate=\"false\"\n    hasEventMode=\"true\"/>\n").unwrap();
    if !t.units.is_empty() {
        writeln!(x, "  {}\n", t.units).unwrap();
    }
    if !t.categories.is_empty() {
        writeln!(x, "  {}\n", t.categories).unwrap();
    }
    if !t.experiment.is_empty() {
        let a: Vec<String> = t
            .experiment
            .iter()
            .map(|(k, v)| format!("{k}=\"{}\"", esc(v)))
            .collect();
        writeln!(x, "  <DefaultExperiment {}/>\n", a.join(" ")).unwrap();
    }
    x.push_str("  <ModelVariables>\n");
    let mut placed_n_modes = false;
    for v in &vars {
        let first = &t.vars[v.members[0]];
        // n_modes goes right after the independent variable, before anything it sizes.
        if !placed_n_modes && first.get("causality") != Some("independent") {
            writeln!(x, "    <UInt64 name=\"{N_MODES}\" valueReference=\"{N_MODES_VR}\" causality=\"structuralParameter\" variability=\"fixed\" start=\"{N_MODES_START}\" min=\"{}\" max=\"{}\" description=\"Number of assumed modes of the arm: the dimension of every per-mode array; set in Configuration Mode\"/>", N_MODES_RANGE.0, N_MODES_RANGE.1).unwrap();
            placed_n_modes = true;
        }
        let mut a = vec![
            format!("name=\"{}\"", esc(&v.name)),
            format!("valueReference=\"{}\"", v.vr),
        ];
        for key in ["causality", "variability", "initial"] {
            if let Some(value) = first.get(key) {
                a.push(format!("{key}=\"{value}\""));
            }
        }
        if let Some(desc) = first.get("description") {
            let desc = match v.pattern {
                Some(_) => array_description(desc),
                None => desc.to_string(),
            };
            a.push(format!("description=\"{}\"", esc(&desc)));
        }
        for key in ["unit", "displayUnit", "nominal", "min", "max"] {
            if let Some(value) = first.get(key) {
                a.push(format!("{key}=\"{}\"", esc(value)));
            }
        }
        if let Some(state) = first.get("derivative") {
            let state: usize = state.parse().expect("derivative index");
            a.push(format!(
                "derivative=\"{}\"",
                vars[of_template[state - 1]].vr
            ));
        }
        let starts: Vec<&str> = v
            .members
            .iter()
            .filter_map(|&m| t.vars[m].get("start"))
            .collect();
        if !starts.is_empty() {
            assert_eq!(
                starts.len(),
                v.members.len(),
                "{model}.xml: {}: start on every member or none",
                v.name
            );
            a.push(format!("start=\"{}\"", starts.join(" ")));
        }
        match v.pattern {
            Some(_) => writeln!(
                x,
                "    <{} {}>\n      <Dimension valueReference=\"{N_MODES_VR}\"/>\n    </{}>",
                v.ty,
                a.join(" "),
                v.ty
            ),
            None => writeln!(x, "    <{} {}/>", v.ty, a.join(" ")),
        }
        .unwrap();
    }
    x.push_str("  </ModelVariables>\n\n  <ModelStructure>\n");
    // One row per FMI 3.0 unknown: the union of its members' dependencies, in variable order.
    let rows = |list: &[(usize, Option<String>)]| -> Vec<(usize, Option<Vec<usize>>)> {
        let mut merged: BTreeMap<usize, Option<Vec<usize>>> = BTreeMap::new();
        for (index, deps) in list {
            let k = of_template[index - 1];
            let deps = deps.as_ref().map(|deps| {
                deps.split_whitespace()
                    .map(|i| of_template[i.parse::<usize>().unwrap() - 1])
                    .collect::<Vec<usize>>()
            });
            let entry = merged.entry(k).or_insert_with(|| Some(Vec::new()));
            match (entry.as_mut(), deps) {
                (Some(all), Some(deps)) => all.extend(deps),
                _ => *entry = None,
            }
        }
        merged
            .into_iter()
            .map(|(k, deps)| {
                (
                    k,
                    deps.map(|mut d| {
                        d.sort();
                        d.dedup();
                        d
                    }),
                )
            })
            .collect()
    };
    // FMI 3.0 reads an InitialUnknown without dependencies as depending on every known: kept so
    // here, since the structural parameter n_modes is a known the FMI 2.0 lists do not name.
    let initial: Vec<(usize, Option<String>)> =
        d.initial_unknowns.iter().map(|(i, _)| (*i, None)).collect();
    let outputs = rows(&d.outputs);
    let derivatives = rows(&d.derivatives);
    let unknowns = rows(&initial);
    for (element, list) in [
        ("Output", &outputs),
        ("ContinuousStateDerivative", &derivatives),
        ("InitialUnknown", &unknowns),
    ] {
        for (k, deps) in list {
            match deps {
                Some(deps) if element != "InitialUnknown" => {
                    let vrs: Vec<String> = deps.iter().map(|&i| vars[i].vr.to_string()).collect();
                    writeln!(
                        x,
                        "    <{element} valueReference=\"{}\" dependencies=\"{}\"/>",
                        vars[*k].vr,
                        vrs.join(" ")
                    )
                }
                _ => writeln!(x, "    <{element} valueReference=\"{}\"/>", vars[*k].vr),
            }
            .unwrap();
        }
    }
    x.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    let token = super::guid_of(&x);
    let text = x.replace(TOKEN_PLACEHOLDER, &token);

    // The Rust table.
    let mut r = String::new();
    writeln!(r, "\n/// The FMI 3.0 interface of {model}, from modelDescription/{model}.xml.\npub static {rust_name}: Fmi3Interface = Fmi3Interface {{").unwrap();
    writeln!(r, "    model_identifier: {model:?},\n    instantiation_token: {token:?},\n    model_description: include_str!(concat!(env!(\"OUT_DIR\"), \"/fmi3/{model}.xml\")),").unwrap();
    writeln!(r, "    n_modes_vr: {N_MODES_VR},\n    n_modes_range: ({}, {}),\n    n_modes_start: {N_MODES_START},", N_MODES_RANGE.0, N_MODES_RANGE.1).unwrap();
    r.push_str("    variables: &[\n");
    writeln!(r, "        Fmi3Variable {{ name: {N_MODES:?}, vr: {N_MODES_VR}, ty: Fmi3Type::UInt64, causality: Fmi3Causality::StructuralParameter, variability: Variability::Fixed, initial: Initial::Exact, pattern: None }},").unwrap();
    for v in &vars {
        let first = &t.vars[v.members[0]];
        let causality = first.get("causality").unwrap_or("local");
        let variability = first.get("variability").unwrap_or("continuous");
        let initial = d.vars[v.members[0]].initial.clone();
        let cap = |s: &str| {
            let mut c = s.chars();
            c.next()
                .map(|h| h.to_uppercase().collect::<String>() + c.as_str())
                .unwrap_or_default()
        };
        writeln!(
            r,
            "        Fmi3Variable {{ name: {:?}, vr: {}, ty: Fmi3Type::{}, causality: Fmi3Causality::{}, variability: Variability::{}, initial: Initial::{}, pattern: {} }},",
            v.name,
            v.vr,
            v.ty,
            cap(causality),
            cap(variability),
            cap(&initial),
            match &v.pattern {
                Some(p) => format!("Some({p:?})"),
                None => "None".into(),
            }
        )
        .unwrap();
    }
    r.push_str("    ],\n");
    let list = |rows: &[(usize, Option<Vec<usize>>)]| -> String {
        rows.iter()
            .map(|(k, _)| vars[*k].vr.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    writeln!(r, "    outputs: &[{}],", list(&outputs)).unwrap();
    writeln!(
        r,
        "    continuous_state_derivatives: &[{}],",
        list(&derivatives)
    )
    .unwrap();
    writeln!(r, "    initial_unknowns: &[{}],", list(&unknowns)).unwrap();
    r.push_str("};\n");
    (text, token, r)
}
