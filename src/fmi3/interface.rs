//! The FMI 3.0 description of an FMU, as build.rs generates it from the FMI 2.0 template
//! (`modelDescription/fmi3.rs`): the variables with their FMI 3.0 types, the structural
//! parameter `n_modes`, and ModelStructure. Each array names the family of the FMI 2.0 variant
//! it stands for (`pattern`, `#` for the mode), so the layer reaches the model of any N through
//! the N-mode variant's value references.

use crate::interface::{Initial, Variability};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fmi3Type {
    Float64,
    Int32,
    UInt64,
    Boolean,
    String,
}

impl Fmi3Type {
    pub fn name(self) -> &'static str {
        match self {
            Fmi3Type::Float64 => "Float64",
            Fmi3Type::Int32 => "Int32",
            Fmi3Type::UInt64 => "UInt64",
            Fmi3Type::Boolean => "Boolean",
            Fmi3Type::String => "String",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fmi3Causality {
    StructuralParameter,
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
    Independent,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fmi3Variable {
    pub name: &'static str,
    pub vr: u32,
    pub ty: Fmi3Type,
    pub causality: Fmi3Causality,
    pub variability: Variability,
    pub initial: Initial,
    /// An array: the FMI 2.0 name of its members with `#` for the mode (`der(delta[#])`).
    pub pattern: Option<&'static str>,
}

#[derive(Debug)]
pub struct Fmi3Interface {
    pub model_identifier: &'static str,
    pub instantiation_token: &'static str,
    /// The packaged modelDescription.xml.
    pub model_description: &'static str,
    pub n_modes_vr: u32,
    /// The values n_modes accepts (inclusive) and its start value.
    pub n_modes_range: (usize, usize),
    pub n_modes_start: usize,
    pub variables: &'static [Fmi3Variable],
    /// ModelStructure: the value references of the Output, ContinuousStateDerivative and
    /// InitialUnknown elements.
    pub outputs: &'static [u32],
    pub continuous_state_derivatives: &'static [u32],
    pub initial_unknowns: &'static [u32],
    /// The InitialUnknowns whose value depends on the structural parameter `n_modes` (a known
    /// of Initialization Mode): it is among their dependencies.
    pub n_modes_dependents: &'static [u32],
}

impl Fmi3Interface {
    pub fn find(&self, vr: u32) -> Option<(usize, &'static Fmi3Variable)> {
        self.variables.iter().enumerate().find(|(_, v)| v.vr == vr)
    }

    pub fn by_name(&self, name: &str) -> Option<&'static Fmi3Variable> {
        self.variables.iter().find(|v| v.name == name)
    }
}

include!(concat!(env!("OUT_DIR"), "/fmi3_interfaces.rs"));

/// Both FMI 3.0 FMUs, the plant first.
pub static ALL: [&Fmi3Interface; 2] = [&FLEXIBLE_ARM_FMI3, &ARM_CONTROLLER_FMI3];
