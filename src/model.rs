//! What the FMI layer needs of a model: value access by reference, initialization, one step,
//! and a copy of its state. Models are safe Rust and know nothing of C; time and the call
//! state machine belong to the FMI layer.

use crate::integrator::Tolerance;
use crate::interface::Interface;
use crate::snapshot::{ReadError, Reader, Writer};

/// Why a model refused a value. `Discard` leaves the instance usable (FMI 2.0 2.1.3 allows it for
/// fmi2SetXXX of a value outside its validity range); `Error` is a broken rule.
#[derive(Debug, Clone, PartialEq)]
pub enum Rejection {
    Discard(String),
    Error(String),
}

/// A step that stopped short: the model's state is the last good one, at `reached`.
#[derive(Debug, Clone, PartialEq)]
pub struct StepStopped {
    pub reached: f64,
    pub why: String,
}

pub trait Model: Send {
    fn interface(&self) -> &'static Interface;

    /// The value of a Real variable, `None` if the model does not know the reference.
    fn get_real(&mut self, vr: u32) -> Option<f64>;
    fn set_real(&mut self, vr: u32, value: f64) -> Result<(), Rejection>;
    /// The range check of `set_real` alone, so that a call with a bad value sets none.
    fn check_real(&self, vr: u32, value: f64) -> Result<(), Rejection>;
    /// Integer and Enumeration variables.
    fn get_integer(&mut self, vr: u32) -> Option<i32>;
    fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), Rejection>;
    fn check_integer(&self, vr: u32, value: i32) -> Result<(), Rejection>;

    /// Whether exit_initialization has run (a restored FMU state must agree with its phase).
    fn is_initialized(&self) -> bool;

    /// fmi2ExitInitializationMode: the parameters are final; check them together and build
    /// whatever depends on them.
    fn exit_initialization(&mut self) -> Result<(), String>;

    /// Advances from `t` by `h` with the inputs held.
    fn do_step(&mut self, t: f64, h: f64, tolerance: Tolerance) -> Result<(), StepStopped>;

    fn clone_box(&self) -> Box<dyn Model>;
    fn save(&self, w: &mut Writer);
    fn load(&mut self, r: &mut Reader) -> Result<(), ReadError>;
}

/// A fresh model with every start value of its modelDescription applied: the XML holds the
/// defaults, the Rust code none of its own.
pub fn with_start_values(mut model: Box<dyn Model>) -> Box<dyn Model> {
    use crate::interface::{Start, VarType};
    for v in model.interface().variables {
        if let Some(Start::Number(x)) = v.start {
            let applied = match v.ty {
                VarType::Real => model.set_real(v.vr, x),
                VarType::Integer | VarType::Enumeration => model.set_integer(v.vr, x as i32),
                VarType::Boolean | VarType::String => Ok(()),
            };
            if let Err(e) = applied {
                panic!("start value of {} rejected by its own model: {e:?}", v.name);
            }
        }
    }
    model
}

/// The option of a model's Integer option parameter (reference `own`) that `value` names, or the
/// error that lists the items (`items`, e.g. "1 = paper, 2 = full").
pub fn option_item<T>(
    vr: u32,
    own: u32,
    value: i32,
    parse: fn(i32) -> Option<T>,
    name: &str,
    items: &str,
) -> Result<T, Rejection> {
    if vr != own {
        return Err(Rejection::Error(format!(
            "value reference {vr} is not settable"
        )));
    }
    parse(value).ok_or_else(|| {
        Rejection::Error(format!(
            "parameter {name} = {value} is not one of its values ({items})"
        ))
    })
}
