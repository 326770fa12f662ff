//! The one parsed form of a modelDescription: build.rs checks it and generates the Rust tables
//! from it, and the N-mode (`n_modes.rs`) and FMI 3.0 (`fmi3.rs`) descriptions are derived from
//! it. `write` gives the text back; for a hand-written template exactly the file, which build.rs
//! checks, so that what is derived from the parsed form is derived from all of the file.

use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;

/// Attributes in the order the file gives them.
pub type Attrs = Vec<(String, String)>;

/// One ScalarVariable: its attributes and its type element's, and what build.rs reads of them.
#[derive(Debug, Clone, Default)]
pub struct Var {
    pub name: String,
    pub vr: u32,
    pub causality: String,
    pub variability: String,
    pub initial: String,
    pub ty: String,
    pub start: Option<String>,
    /// Index (1-based) of the state this variable is the derivative of.
    pub derivative: Option<usize>,
    pub nominal: Option<String>,
    pub attrs: Attrs,
    pub type_attrs: Attrs,
}

impl Var {
    pub fn new(attrs: Attrs, ty: String, type_attrs: Attrs) -> Var {
        let find =
            |list: &Attrs, key: &str| list.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone());
        let causality = find(&attrs, "causality").unwrap_or("local".into());
        let variability = find(&attrs, "variability").unwrap_or("continuous".into());
        let initial =
            find(&attrs, "initial").unwrap_or_else(|| default_initial(&causality, &variability));
        Var {
            name: find(&attrs, "name").expect("a ScalarVariable has a name"),
            vr: find(&attrs, "valueReference")
                .expect("a ScalarVariable has a valueReference")
                .parse()
                .expect("valueReference is an integer"),
            causality,
            variability,
            initial,
            start: find(&type_attrs, "start"),
            nominal: find(&type_attrs, "nominal"),
            derivative: find(&type_attrs, "derivative")
                .map(|i| i.parse().expect("derivative is an index")),
            ty,
            attrs,
            type_attrs,
        }
    }

    /// An attribute of the variable or of its type element.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .chain(&self.type_attrs)
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// The same variable with attribute `key` (of either element, where it is) set to `value`.
    pub fn with(&self, key: &str, value: &str) -> Var {
        let (mut attrs, mut type_attrs) = (self.attrs.clone(), self.type_attrs.clone());
        let slot = attrs
            .iter_mut()
            .chain(type_attrs.iter_mut())
            .find(|(k, _)| k == key)
            .unwrap_or_else(|| panic!("{} has no attribute {key}", self.name));
        slot.1 = value.to_string();
        Var::new(attrs, self.ty.clone(), type_attrs)
    }
}

/// An element of the description's head written one attribute a line (ModelExchange, ...).
#[derive(Debug, Clone, Default)]
pub struct Element {
    pub tag: String,
    pub attrs: Attrs,
}

/// A ModelStructure list: (1-based variable index, its `dependencies` as written).
pub type Unknowns = Vec<(usize, Option<String>)>;

#[derive(Debug, Clone, Default)]
pub struct Description {
    /// The text before the root element (the XML declaration and a comment).
    pub prolog: String,
    /// The root element's attributes (fmiVersion, modelName, guid, ...).
    pub root: Attrs,
    /// ModelExchange and CoSimulation.
    pub capabilities: Vec<Element>,
    /// The text from the last capability to ModelVariables (units, categories, experiment).
    pub sections: String,
    pub model_identifier: String,
    pub me_identifier: String,
    pub log_categories: Vec<String>,
    /// DefaultExperiment's attributes.
    pub experiment: Attrs,
    /// The UnitDefinitions and LogCategories elements as written.
    pub units: String,
    pub categories: String,
    pub vars: Vec<Var>,
    pub outputs: Unknowns,
    pub derivatives: Unknowns,
    pub initial_unknowns: Unknowns,
}

impl Description {
    /// DefaultExperiment/@tolerance.
    pub fn tolerance(&self) -> Option<&str> {
        self.experiment
            .iter()
            .find(|(k, _)| k == "tolerance")
            .map(|(_, v)| v.as_str())
    }

    pub fn root_attr(&self, key: &str) -> Option<&str> {
        self.root
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

pub fn attrs(e: &BytesStart) -> Attrs {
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

/// The element `<tag>...</tag>` of `text` as written, empty if absent.
fn section(text: &str, tag: &str) -> String {
    let open = format!("<{tag}>");
    let close = format!("</{tag}>");
    match (text.find(&open), text.find(&close)) {
        (Some(a), Some(b)) => text[a..b + close.len()].to_string(),
        _ => String::new(),
    }
}

pub fn parse(text: &str) -> Description {
    let mut reader = Reader::from_str(text);
    let mut d = Description {
        units: section(text, "UnitDefinitions"),
        categories: section(text, "LogCategories"),
        ..Description::default()
    };
    let mut list = String::new();
    let mut in_vars = false;
    let mut pending: Option<Attrs> = None;
    let mut after_capabilities = 0;
    loop {
        let before = reader.buffer_position() as usize;
        match reader.read_event().expect("well-formed XML") {
            Event::Eof => break,
            Event::Start(e) | Event::Empty(e) => {
                let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                let a = attrs(&e);
                let get = |key: &str| a.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone());
                match tag.as_str() {
                    "fmiModelDescription" => {
                        d.prolog = text[..before].to_string();
                        d.root = a.clone();
                    }
                    "CoSimulation" | "ModelExchange" => {
                        let id = get("modelIdentifier").expect("modelIdentifier");
                        match tag.as_str() {
                            "CoSimulation" => d.model_identifier = id,
                            _ => d.me_identifier = id,
                        }
                        d.capabilities.push(Element {
                            tag: tag.clone(),
                            attrs: a.clone(),
                        });
                        after_capabilities = reader.buffer_position() as usize;
                    }
                    "DefaultExperiment" => d.experiment = a.clone(),
                    "Category" => d.log_categories.push(get("name").expect("name")),
                    "ModelVariables" => {
                        in_vars = true;
                        d.sections = text[after_capabilities..before].to_string();
                    }
                    "Outputs" | "InitialUnknowns" | "Derivatives" => list = tag.clone(),
                    "ScalarVariable" => pending = Some(a.clone()),
                    "Real" | "Integer" | "Enumeration" | "Boolean" | "String" if in_vars => {
                        let attrs = pending
                            .take()
                            .expect("a type element inside a ScalarVariable");
                        d.vars.push(Var::new(attrs, tag.clone(), a.clone()));
                    }
                    "Unknown" => {
                        let index: usize = get("index")
                            .expect("index")
                            .parse()
                            .expect("index is an integer");
                        let row = (index, get("dependencies"));
                        match list.as_str() {
                            "Outputs" => d.outputs.push(row),
                            "Derivatives" => d.derivatives.push(row),
                            "InitialUnknowns" => d.initial_unknowns.push(row),
                            _ => panic!("Unknown in unsupported section {list}"),
                        }
                    }
                    _ => {}
                }
            }
            Event::End(e) if e.name().as_ref() == b"ModelVariables" => in_vars = false,
            Event::End(e) if e.name().as_ref() == b"ScalarVariable" => {
                if let Some(a) = pending.take() {
                    let name = a.iter().find(|(k, _)| k == "name").map(|(_, v)| v.clone());
                    panic!("variable {name:?} has no type element");
                }
            }
            _ => {}
        }
    }
    d
}

/// An attribute value as the templates write it: only what must be escaped is.
fn escape(value: &str) -> String {
    value
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('"', "&quot;")
}

fn attr_text(attrs: &Attrs, separator: &str) -> String {
    attrs
        .iter()
        .map(|(k, v)| format!("{separator}{k}=\"{}\"", escape(v)))
        .collect()
}

/// The description as text, in the templates' layout: one attribute a line in the head, one
/// variable in two lines with its index in a comment, ModelStructure one unknown a line.
pub fn write(d: &Description) -> String {
    let mut out = d.prolog.clone();
    out.push_str("<fmiModelDescription");
    out.push_str(&attr_text(&d.root, "\n  "));
    out.push('>');
    for e in &d.capabilities {
        out.push_str(&format!(
            "\n\n  <{}{}/>",
            e.tag,
            attr_text(&e.attrs, "\n    ")
        ));
    }
    out.push_str(&d.sections);
    out.push_str("<ModelVariables>\n");
    for (k, v) in d.vars.iter().enumerate() {
        out.push_str(&format!(
            "    <!-- {} --><ScalarVariable{}>\n      <{}{}/></ScalarVariable>\n",
            k + 1,
            attr_text(&v.attrs, " "),
            v.ty,
            attr_text(&v.type_attrs, " ")
        ));
    }
    out.push_str("  </ModelVariables>\n\n  <ModelStructure>\n");
    for (name, list) in [
        ("Outputs", &d.outputs),
        ("Derivatives", &d.derivatives),
        ("InitialUnknowns", &d.initial_unknowns),
    ] {
        if list.is_empty() {
            continue;
        }
        out.push_str(&format!("    <{name}>\n"));
        for (u, deps) in list {
            match deps {
                Some(deps) => out.push_str(&format!(
                    "      <Unknown index=\"{u}\" dependencies=\"{deps}\"/>\n"
                )),
                None => out.push_str(&format!("      <Unknown index=\"{u}\"/>\n")),
            }
        }
        out.push_str(&format!("    </{name}>\n"));
    }
    out.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    out
}
