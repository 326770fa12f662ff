//! The description of an FMU's variables, as build.rs generates it from modelDescription/*.xml.
//! The FMI layer checks every get and set against it; the models only map value references.

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    Real,
    Integer,
    Enumeration,
    Boolean,
    String,
}

impl VarType {
    /// The fmi2Get/Set function family that reaches a variable of this type.
    pub fn base(self) -> BaseType {
        match self {
            VarType::Real => BaseType::Real,
            VarType::Integer | VarType::Enumeration => BaseType::Integer,
            VarType::Boolean => BaseType::Boolean,
            VarType::String => BaseType::String,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaseType {
    Real = 0,
    Integer = 1,
    Boolean = 2,
    String = 3,
}

impl BaseType {
    pub fn name(self) -> &'static str {
        match self {
            BaseType::Real => "Real",
            BaseType::Integer => "Integer",
            BaseType::Boolean => "Boolean",
            BaseType::String => "String",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
    Independent,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
    None,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Start {
    Number(f64),
    String(&'static str),
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable {
    pub name: &'static str,
    pub vr: u32,
    pub ty: VarType,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Initial,
    pub start: Option<Start>,
}

#[derive(Debug)]
pub struct Interface {
    pub model_identifier: &'static str,
    pub guid: &'static str,
    /// The packaged modelDescription.xml, GUID filled in.
    pub model_description: &'static str,
    pub variables: &'static [Variable],
    /// Value references listed under ModelStructure/InitialUnknowns.
    pub initial_unknowns: &'static [u32],
    pub log_categories: &'static [&'static str],
    /// DefaultExperiment/@tolerance: the integrator's relative tolerance unless the importer sets one.
    pub default_tolerance: f64,
    /// The continuous states (Model Exchange's x), in the order of ModelStructure/Derivatives,
    /// and the derivative variable of each.
    pub states: &'static [u32],
    pub derivatives: &'static [u32],
    /// Each state's nominal value (its `nominal` attribute, else 1).
    pub nominals: &'static [f64],
    /// The Real inputs in the modelDescription's order: the layout of input seeds.
    pub inputs: &'static [u32],
    /// ModelStructure's exact dependencies: (unknown, the inputs and states it depends on).
    pub output_dependencies: &'static [(u32, &'static [u32])],
    pub derivative_dependencies: &'static [(u32, &'static [u32])],
    /// InitialUnknowns' exact dependencies: (unknown, the knowns of Initialization Mode it
    /// depends on: inputs, exact variables, time).
    pub initial_dependencies: &'static [(u32, &'static [u32])],
    /// Number of assumed modes of the arm this interface carries.
    pub modes: usize,
}

impl Interface {
    /// The variable with this value reference reached through the `base` family of functions.
    pub fn find(&self, base: BaseType, vr: u32) -> Option<&'static Variable> {
        self.variables
            .iter()
            .find(|v| v.vr == vr && v.ty.base() == base)
    }

    pub fn by_name(&self, name: &str) -> Option<&'static Variable> {
        self.variables.iter().find(|v| v.name == name)
    }
}

/// The head and zero-based index of a structured array name `head[j]` (j from 1, 2.2.9), so
/// `indexed("zeta[2]") == Some(("zeta", 1))`; `None` for a scalar name.
pub fn indexed(name: &str) -> Option<(&str, usize)> {
    let (head, rest) = name.split_once('[')?;
    let j: usize = rest.strip_suffix(']')?.parse().ok()?;
    Some((head, j.checked_sub(1)?))
}

include!(concat!(env!("OUT_DIR"), "/interfaces.rs"));
