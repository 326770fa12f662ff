//! `Block`: the equations and parameters of one FMU, which both FMI interfaces export: parameters
//! and inputs u, continuous states x, their derivatives dx/dt = f(x, u), outputs y = g(x, u), and
//! the exact partial derivatives of f and g. Blocks are safe Rust and know nothing of C; the FMI
//! layer owns time, the state vector x, the call state machines, and the Co-Simulation stepper
//! that integrates f. A block without states (the controller) is the same trait with x empty.

use crate::byte_codec::{ReadError, Reader, Writer};
use crate::interface::Interface;

/// Why a model refused a value. `Discard` leaves the instance usable (FMI 2.0 2.1.3 allows it for
/// fmi2SetXXX of a value outside its validity range); `Error` is a broken rule.
#[derive(Debug, Clone, PartialEq)]
pub enum Rejection {
    Discard(String),
    Error(String),
}

/// How a breach of a validity rule reaches the importer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    /// The equations still hold approximately: reported (logger status fmi2Warning) each time
    /// the state enters the breach, and the call goes on with fmi2OK.
    Soft,
    /// The model has no meaning there: the state is refused (fmi2Discard).
    Hard,
}

/// One rule of a model's validity range, by the name its messages carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ValidityRule {
    pub name: &'static str,
    pub severity: Severity,
}

/// A set of validity rules, bit i for rule i of `Block::validity_rules` (at most 32).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Breaches(pub u32);

impl Breaches {
    pub const NONE: Breaches = Breaches(0);

    pub fn with(self, rule: usize, broken: bool) -> Breaches {
        Breaches(self.0 | (broken as u32) << rule)
    }

    pub fn contains(self, rule: usize) -> bool {
        self.0 >> rule & 1 == 1
    }

    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The rules in `self` and not in `other`.
    pub fn minus(self, other: Breaches) -> Breaches {
        Breaches(self.0 & !other.0)
    }

    /// The rule indices in the set, in order.
    pub fn iter(self) -> impl Iterator<Item = usize> {
        (0..32).filter(move |&i| self.contains(i))
    }
}

pub trait Block: Send {
    fn interface(&self) -> &'static Interface;

    /// A Real variable other than time, a state or a state derivative (the layer answers those):
    /// inputs, parameters, outputs and locals, at the state `x`. `None` if unknown or not defined
    /// for the present parameters.
    fn get_real(&mut self, vr: u32, x: &[f64]) -> Option<f64>;
    fn set_real(&mut self, vr: u32, value: f64) -> Result<(), Rejection>;
    /// The range check of `set_real` alone, so that a call with a bad value sets none.
    fn check_real(&self, vr: u32, value: f64) -> Result<(), Rejection>;
    /// `set_real` of a value `check_real` has just accepted (`Ok`): a layer that checked a
    /// whole call's values first need not have each checked again as it is set.
    fn set_checked_real(&mut self, vr: u32, value: f64) -> Result<(), Rejection> {
        self.set_real(vr, value)
    }
    /// One call's Real values when every one is an input and finite (the values every
    /// communication step exchanges): all set, and true; otherwise none set, and false (the
    /// layer then checks and sets each).
    fn set_finite_inputs(&mut self, _vrs: &[u32], _values: &[f64]) -> bool {
        false
    }
    /// Integer variables.
    fn get_integer(&mut self, vr: u32) -> Option<i32>;
    fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), Rejection>;
    fn check_integer(&self, vr: u32, value: i32) -> Result<(), Rejection>;
    /// Boolean variables (none unless a model has them).
    fn get_boolean(&mut self, _vr: u32) -> Option<bool> {
        None
    }
    fn set_boolean(&mut self, vr: u32, _value: bool) -> Result<(), Rejection> {
        Err(Rejection::Error(format!(
            "value reference {vr} is not settable"
        )))
    }

    /// The continuous state the parameters start from (theta_start, ...).
    fn start_states(&self, x: &mut [f64]);

    /// The state a parameter is the start value of (its index in x), if any: in Initialization
    /// Mode that state's partial derivative with respect to the parameter is 1.
    fn start_parameter(&self, _vr: u32) -> Option<usize> {
        None
    }

    /// Builds what the equations need from the present parameters (matrices, a design); cheap
    /// once built. Every evaluation below requires it to have succeeded.
    fn prepare(&mut self) -> Result<(), String>;

    /// The model's validity rules, in a fixed order: bit i of a `Breaches` set is rule i.
    fn validity_rules(&self) -> &'static [ValidityRule] {
        &[]
    }

    /// The rules the state `x` at the accepted point `t` breaks. Called once per accepted
    /// point (a communication point, a completed integrator step), never on trial states, so
    /// a model may keep a record over them (and must be cheap: no allocation).
    fn breaches(&mut self, _t: f64, _x: &[f64]) -> Breaches {
        Breaches::NONE
    }

    /// `breaches` at an accepted point the caller has found inside every hard limit (a step's
    /// end the stepper kept): the same set and record, the hard rules not evaluated again.
    fn breaches_inside_hard(&mut self, t: f64, x: &[f64]) -> Breaches {
        self.breaches(t, x)
    }

    /// The hard rules alone, at any state (a trial state too): no record is touched.
    fn hard_breaches(&self, _x: &[f64]) -> Breaches {
        Breaches::NONE
    }

    /// Why the state `x` breaks rule `rule` (an index of `validity_rules`), with the numbers.
    fn explain_breach(&self, rule: usize, _x: &[f64]) -> String {
        format!("validity rule {rule} is broken")
    }

    /// Why `get_real` has no value for `vr` in the present state and inputs, when the reason
    /// is not the parameters (`prepare` reports those): the FMI layer logs it.
    fn why_unavailable(&mut self, _vr: u32) -> Option<String> {
        None
    }

    /// Whether exit_initialization has run (a restored FMU state must agree with its phase).
    fn is_initialized(&self) -> bool;

    /// fmi2ExitInitializationMode: the parameters are final; check them together.
    fn exit_initialization(&mut self) -> Result<(), String>;

    /// dx = f(x, u), with the inputs as set.
    fn derivatives(&self, x: &[f64], dx: &mut [f64]);

    /// The directional derivative of f at (x, u) along (dx, du): `out` = df/dx dx + df/du du.
    /// `du` is laid out as `Interface::inputs`.
    fn derivatives_directional(&self, x: &[f64], dx: &[f64], du: &[f64], out: &mut [f64]);

    /// The directional derivative of the output or local `vr` (not a state or derivative) at
    /// (x, u) along (dx, du); `None` if `vr` has none.
    fn output_directional(&self, vr: u32, x: &[f64], dx: &[f64], du: &[f64]) -> Option<f64>;

    fn clone_box(&self) -> Box<dyn Block>;
    fn save(&self, w: &mut Writer);
    fn load(&mut self, r: &mut Reader) -> Result<(), ReadError>;
}

/// A fresh model with every start value of its modelDescription applied: the XML holds the
/// defaults, the Rust code none of its own.
pub fn with_start_values(mut model: Box<dyn Block>) -> Box<dyn Block> {
    use crate::interface::{Start, VarType};
    for v in model.interface().variables {
        if let Some(Start::Number(x)) = v.start {
            let applied = match v.ty {
                VarType::Real => model.set_real(v.vr, x),
                VarType::Integer | VarType::Enumeration => model.set_integer(v.vr, x as i32),
                VarType::Boolean => model.set_boolean(v.vr, x != 0.0),
                VarType::String => Ok(()),
            };
            if let Err(e) = applied {
                panic!("start value of {} rejected by its own model: {e:?}", v.name);
            }
        }
    }
    model
}
