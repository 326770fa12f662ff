//! fmi2Get/SetReal, Integer, Boolean (2.1.7): the value references looked up, the tables'
//! conditions on each variable (3.2.3, 4.2.4) checked, the values range-checked by the model.

use super::{Instance, Role, Slot, Status};
use crate::block::{Block, Rejection};
use crate::fmi2::state::{Func, State};
use crate::interface::{BaseType, Causality, Initial, Variability, Variable};

/// The numbered cells of the tables in 3.2.3 and 4.2.4, for one variable.
pub(super) fn settable_in(v: &Variable, state: State) -> bool {
    let not_constant = v.variability != Variability::Constant;
    match state {
        // 4.2.4 excludes inputs here; fmpy sets their start values here all the same, and
        // accepting them breaks no rule an importer relies on.
        State::Instantiated => {
            v.causality == Causality::Input
                || (not_constant && matches!(v.initial, Initial::Exact | Initial::Approx))
        }
        State::InitializationMode => {
            (not_constant && v.initial == Initial::Exact) || v.causality == Causality::Input
        }
        State::StepComplete | State::EventMode => {
            v.causality == Causality::Input
                || (v.causality == Causality::Parameter && v.variability == Variability::Tunable)
        }
        // 3.2.3 cell 5: continuous inputs (and the states: `set_real_with_states`).
        State::ContinuousTimeMode => {
            v.causality == Causality::Input && v.variability == Variability::Continuous
        }
        _ => false,
    }
}

impl Instance {
    #[inline]
    pub(super) fn slot(&mut self, f: Func, base: BaseType, vr: u32) -> Result<Slot, Status> {
        match self
            .by_vr
            .get(vr as usize)
            .and_then(|slots| slots[base as usize])
        {
            Some(v) => Ok(v),
            None => Err(self.no_slot(f, base, vr)),
        }
    }

    /// Why `vr` names no variable of type `base`, reported.
    #[cold]
    fn no_slot(&mut self, f: Func, base: BaseType, vr: u32) -> Status {
        let kind = self
            .interface
            .variables
            .iter()
            .find(|v| v.vr == vr)
            .map(|v| v.ty.base());
        let msg = match kind {
            Some(other) => format!(
                "value reference {vr} is a{} {} variable, not {}",
                if other == BaseType::Integer { "n" } else { "" },
                other.name(),
                base.name()
            ),
            None => format!("unknown value reference {vr} (not in the modelDescription)"),
        };
        self.fail(f, &msg)
    }

    /// Every variable may be read wherever fmi2GetXXX is allowed, Initialization Mode included:
    /// 4.2.4 promises only outputs there, but engines (libcosim's default observers) read all
    /// variables at that point and abort on an error, and every value is defined by then.
    /// The role of a Real variable, without reporting anything.
    pub(super) fn slot_quiet(&self, vr: u32) -> Option<Role> {
        self.by_vr
            .get(vr as usize)
            .and_then(|slots| slots[BaseType::Real as usize])
            .map(|s| s.role)
    }

    #[inline]
    fn check_get(&mut self, f: Func, base: BaseType, vr: u32) -> Result<Slot, Status> {
        self.slot(f, base, vr)
    }

    #[inline]
    fn check_set(&mut self, f: Func, base: BaseType, vr: u32) -> Result<&'static Variable, Status> {
        let slot = self.slot(f, base, vr)?;
        if slot.settable & (1 << self.state as u16) == 0 {
            return Err(self.not_settable(f, slot.var));
        }
        Ok(slot.var)
    }

    /// Why `v` may not be set in this state, reported.
    #[cold]
    fn not_settable(&mut self, f: Func, v: &'static Variable) -> Status {
        let state = self.state.name();
        let what = match (v.causality, v.variability) {
            (Causality::Output | Causality::Local | Causality::CalculatedParameter, _) => {
                "is calculated by the FMU and can never be set"
            }
            (Causality::Independent, _) => "is the independent variable and can never be set",
            (Causality::Parameter, Variability::Fixed) => {
                "is a fixed parameter: settable only before fmi2ExitInitializationMode"
            }
            _ => "cannot be set",
        };
        self.fail(f, &format!("{} {what} (state {state})", v.name))
    }

    fn rejected(&mut self, f: Func, v: &Variable, r: Rejection) -> Status {
        match r {
            Rejection::Discard(msg) => {
                self.log(Status::Discard, &format!("{}: {}: {msg}", f.name(), v.name));
                Status::Discard
            }
            Rejection::Error(msg) => self.fail(f, &msg),
        }
    }

    /// fmi2GetReal: time from the clock, states from x, state derivatives evaluated at x, the
    /// rest from the model at x.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        let f = Func::GetReal;
        let mut status = Status::Ok;
        let mut evaluated = false;
        let read = self.get_time_and_states(vrs, out);
        let (vrs, out) = (&vrs[read..], &mut out[read..]);
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let found = match self.check_get(f, BaseType::Real, vr) {
                Ok(s) => s,
                Err(s) => return s,
            };
            let value = match found.role {
                Role::Independent => Some(self.clock.time),
                Role::State(i) => Some(self.x[i]),
                // f(x, u) once per call, however many derivatives are read.
                Role::Derivative(i) if evaluated => Some(self.scratch.dx[i]),
                Role::Derivative(i) => match self.evaluate_derivatives(f) {
                    Ok(()) => {
                        evaluated = true;
                        Some(self.scratch.dx[i])
                    }
                    Err(s) => return s,
                },
                Role::Block => self.block.get_real(vr, &self.x),
            };
            match value {
                Some(v) if v.is_finite() => *slot = v,
                // States an ME importer set may be finite but overflow the
                // equations. The value is written, and the status says it is not usable.
                Some(v) => {
                    *slot = v;
                    status = self.out_of_range(f, found.var.name, v);
                }
                None => return self.unavailable(f, found.var),
            }
        }
        status
    }

    /// The leading time and states of an fmi2GetReal call (what a master reads every step)
    /// written to `out`, in a loop that calls nothing; how many. It stops at the first other
    /// reference, or a state that is not finite, for `get_real` to go on from with every check
    /// and report.
    #[inline]
    fn get_time_and_states(&self, vrs: &[u32], out: &mut [f64]) -> usize {
        for (k, (&vr, slot)) in vrs.iter().zip(out.iter_mut()).enumerate() {
            let value = match self.slot_quiet(vr) {
                Some(Role::State(i)) => self.x[i],
                Some(Role::Independent) => self.clock.time,
                _ => return k,
            };
            if !value.is_finite() {
                return k;
            }
            *slot = value;
        }
        vrs.len().min(out.len())
    }

    /// fmi2Discard for a result that is not finite (2.1.3: the solver may retry elsewhere).
    pub(super) fn out_of_range(&self, f: Func, name: &str, v: f64) -> Status {
        let t = self.clock.time;
        self.log(
            Status::Discard,
            &format!("{}: {name} = {v} at t = {t}: the state is outside the range the equations can be evaluated in", f.name()),
        );
        Status::Discard
    }

    /// A value the model cannot give: its parameters do not describe an arm (the reason), or
    /// the variable has no value of this type.
    fn unavailable(&mut self, f: Func, v: &Variable) -> Status {
        let why = match self.block.prepare() {
            Err(why) => why,
            Ok(()) => match self.block.why_unavailable(v.vr) {
                // The inputs or the state, not the parameters: like a value out of range, the
                // importer may go on from elsewhere (2.1.3), so fmi2Discard.
                Some(why) => {
                    let message = format!("{}: {} is not available: {why}", f.name(), v.name);
                    self.report(Status::Discard, &message);
                    return Status::Discard;
                }
                None => format!("no value in state {}", self.state.name()),
            },
        };
        self.fail(f, &format!("{} is not available: {why}", v.name))
    }

    /// dx = f(x, u) into the scratch vector, after the model is prepared.
    pub(super) fn evaluate_derivatives(&mut self, f: Func) -> Result<(), Status> {
        if let Err(why) = self.block.prepare() {
            return Err(self.fail(f, &format!("the equations cannot be evaluated: {why}")));
        }
        self.block.derivatives(&self.x, &mut self.scratch.dx);
        Ok(())
    }

    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        let f = Func::GetInteger;
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let found = match self.check_get(f, BaseType::Integer, vr) {
                Ok(s) => s,
                Err(s) => return s,
            };
            match self.block.get_integer(vr) {
                Some(v) => *slot = v,
                None => return self.unavailable(f, found.var),
            }
        }
        Status::Ok
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        let is_state = |s: &Self, vr: u32| matches!(s.slot_quiet(vr), Some(Role::State(_)));
        if self.state == State::ContinuousTimeMode && vrs.iter().any(|&vr| is_state(self, vr)) {
            return self.set_real_with_states(vrs, values);
        }
        self.set_values::<Reals>(vrs, values)
    }

    /// 3.2.3 cell 5 (with the FMI 2.0.1 clarification): in Continuous-Time Mode a continuous-time
    /// state may be set with fmi2SetReal, like fmi2SetContinuousStates for one element. The same
    /// all-or-nothing checks as `set_values`; a non-finite state is discarded and not set.
    fn set_real_with_states(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        let f = Func::SetReal;
        for &vr in vrs {
            if !matches!(self.slot_quiet(vr), Some(Role::State(_))) {
                if let Err(s) = self.check_set(f, BaseType::Real, vr) {
                    return s;
                }
            }
        }
        for (&vr, &v) in vrs.iter().zip(values) {
            let state = matches!(self.slot_quiet(vr), Some(Role::State(_)));
            if !state {
                if let Err(Rejection::Error(msg)) = self.block.check_real(vr, v) {
                    return self.fail(f, &msg);
                }
            }
        }
        let mut worst = Status::Ok;
        for (&vr, &v) in vrs.iter().zip(values) {
            let var = self
                .interface
                .find(BaseType::Real, vr)
                .expect("checked above");
            let result = match self.slot_quiet(vr) {
                Some(Role::State(i)) if v.is_finite() => {
                    self.x[i] = v;
                    Ok(())
                }
                Some(Role::State(_)) => Err(Rejection::Discard(format!(
                    "state {} = {v} must be finite; kept {}",
                    var.name,
                    self.x[self.interface.states.iter().position(|&r| r == vr).unwrap()]
                ))),
                _ => self.block.set_real(vr, v),
            };
            if let Err(r) = result {
                let s = self.rejected(f, var, r);
                if s >= Status::Error {
                    return s;
                }
                worst = worst.max(s);
            }
        }
        worst
    }

    /// fmi2SetReal/Integer/Boolean: every reference and value is checked before any is set, so
    /// a call that breaks a rule sets nothing; a value the model discards leaves the others
    /// set. A call `S::batch` takes whole (finite inputs) is set at once; else, when every value
    /// passed its check, each is set by `S::set_checked`, without the check again; else by
    /// `S::set`, which checks again and says which it discards.
    fn set_values<S: Setter>(&mut self, vrs: &[u32], values: &[S::Value]) -> Status {
        for &vr in vrs {
            if let Err(s) = self.check_set(S::FUNC, S::BASE, vr) {
                return s;
            }
        }
        let worst = match S::batch(self.block.as_mut(), vrs, values) {
            true => Status::Ok,
            false => self.set_each::<S>(vrs, values),
        };
        let starting = matches!(self.state, State::Instantiated | State::InitializationMode);
        if starting && worst < Status::Error {
            // Until initialization ends, the states are the ones the parameters start from.
            self.block.start_states(&mut self.x);
        }
        worst
    }

    /// `set_values` past the references' checks: each value checked, then each set.
    fn set_each<S: Setter>(&mut self, vrs: &[u32], values: &[S::Value]) -> Status {
        let mut all_accepted = true;
        for (&vr, &x) in vrs.iter().zip(values) {
            match S::check(self.block.as_ref(), vr, x) {
                Ok(()) => {}
                Err(Rejection::Error(msg)) => return self.fail(S::FUNC, &msg),
                Err(Rejection::Discard(_)) => all_accepted = false,
            }
        }
        let mut worst = Status::Ok;
        for (&vr, &x) in vrs.iter().zip(values) {
            let block = self.block.as_mut();
            let result = match all_accepted {
                true => S::set_checked(block, vr, x),
                false => S::set(block, vr, x),
            };
            if let Err(r) = result {
                let v = self.interface.find(S::BASE, vr).expect("checked above");
                let s = self.rejected(S::FUNC, v, r);
                if s >= Status::Error {
                    return s;
                }
                worst = worst.max(s);
            }
        }
        worst
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        self.set_values::<Integers>(vrs, values)
    }

    /// fmi2GetBoolean: fmi2True is 1, fmi2False 0.
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        let f = Func::GetBoolean;
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let found = match self.check_get(f, BaseType::Boolean, vr) {
                Ok(s) => s,
                Err(s) => return s,
            };
            match self.block.get_boolean(vr) {
                Some(v) => *slot = v as i32,
                None => return self.unavailable(f, found.var),
            }
        }
        Status::Ok
    }

    /// fmi2SetBoolean: any nonzero value is fmi2True (2.1.2: fmi2Boolean is an int).
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        self.set_values::<Booleans>(vrs, values)
    }

    /// String variables: the models have none, but references are still checked.
    pub fn check_untyped(&mut self, f: Func, base: BaseType, vrs: &[u32]) -> Status {
        for &vr in vrs {
            let checked = match f {
                Func::GetBoolean | Func::GetString => self.check_get(f, base, vr).map(|s| s.var),
                _ => self.check_set(f, base, vr),
            };
            if let Err(s) = checked {
                return s;
            }
        }
        if vrs.is_empty() {
            Status::Ok
        } else {
            self.fail(f, "no variable of this type exists")
        }
    }

    pub fn unsupported(&mut self, f: Func, why: &str) -> Status {
        self.fail(f, &format!("not supported: {why}"))
    }
}

/// How fmi2SetReal, fmi2SetInteger and fmi2SetBoolean reach the model: the function, the type
/// of its references, the model's check of a value and its setters.
trait Setter {
    type Value: Copy;
    const FUNC: Func;
    const BASE: BaseType;
    fn check(m: &dyn Block, vr: u32, x: Self::Value) -> Result<(), Rejection>;
    fn set(m: &mut dyn Block, vr: u32, x: Self::Value) -> Result<(), Rejection>;
    /// `set` of a value `check` has just accepted.
    fn set_checked(m: &mut dyn Block, vr: u32, x: Self::Value) -> Result<(), Rejection> {
        Self::set(m, vr, x)
    }
    /// A whole call set at once (true), or none of it (false).
    fn batch(_m: &mut dyn Block, _vrs: &[u32], _xs: &[Self::Value]) -> bool {
        false
    }
}

struct Reals;
struct Integers;
/// Nonzero is fmi2True.
struct Booleans;

impl Setter for Reals {
    type Value = f64;
    const FUNC: Func = Func::SetReal;
    const BASE: BaseType = BaseType::Real;
    fn check(m: &dyn Block, vr: u32, x: f64) -> Result<(), Rejection> {
        m.check_real(vr, x)
    }
    fn set(m: &mut dyn Block, vr: u32, x: f64) -> Result<(), Rejection> {
        m.set_real(vr, x)
    }
    fn set_checked(m: &mut dyn Block, vr: u32, x: f64) -> Result<(), Rejection> {
        m.set_checked_real(vr, x)
    }
    fn batch(m: &mut dyn Block, vrs: &[u32], xs: &[f64]) -> bool {
        m.set_finite_inputs(vrs, xs)
    }
}

impl Setter for Integers {
    type Value = i32;
    const FUNC: Func = Func::SetInteger;
    const BASE: BaseType = BaseType::Integer;
    fn check(m: &dyn Block, vr: u32, x: i32) -> Result<(), Rejection> {
        m.check_integer(vr, x)
    }
    fn set(m: &mut dyn Block, vr: u32, x: i32) -> Result<(), Rejection> {
        m.set_integer(vr, x)
    }
}

impl Setter for Booleans {
    type Value = i32;
    const FUNC: Func = Func::SetBoolean;
    const BASE: BaseType = BaseType::Boolean;
    fn check(_: &dyn Block, _: u32, _: i32) -> Result<(), Rejection> {
        Ok(())
    }
    fn set(m: &mut dyn Block, vr: u32, x: i32) -> Result<(), Rejection> {
        m.set_boolean(vr, x != 0)
    }
}
