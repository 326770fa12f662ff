//! One FMU instance, safe: the clock, the continuous state x, the state machine, argument and
//! access checks, logging. The Model Exchange functions are in `me.rs`, the Co-Simulation stepper
//! in `cs.rs`, FMU states in `fmu_state.rs`. The C boundary (`fmi2::exports`) only turns pointers
//! into slices and calls in.

use super::state::{Func, Kind, State};
use crate::block::{Block, Breaches, Rejection, Severity};
use crate::integrator::Dopri5;
use crate::interface::{BaseType, Causality, Initial, Interface, Variability, Variable};
use std::collections::HashMap;

#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
    Pending = 5,
}

/// The importer's logger, wrapped by the boundary: (status, category, message).
pub type Logger = Box<dyn Fn(Status, &str, &str) + Send>;

pub use crate::cosim::TIME_MATCH_TOLERANCE;

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Clock {
    pub time: f64,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub tolerance: f64,
    pub experiment_set: bool,
    /// Co-Simulation: where the last step ended, or stopped. Model Exchange: the time of the
    /// last completed integrator step or event, before which fmi2SetTime may not go (3.2.3).
    pub last_successful_time: f64,
}

impl Clock {
    pub fn new(interface: &Interface) -> Self {
        Clock {
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            tolerance: interface.default_tolerance,
            experiment_set: false,
            last_successful_time: 0.0,
        }
    }
}

/// What a variable is to the layer: the independent variable and the continuous states and
/// their derivatives are the layer's own; everything else is the model's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Role {
    Independent,
    State(usize),
    Derivative(usize),
    Block,
}

#[derive(Debug, Clone, Copy)]
pub(super) struct Slot {
    pub var: &'static Variable,
    pub role: Role,
}

/// The lookup table behind `Instance::variable`; value references are small (under 256 here).
fn index_by_reference(interface: &'static Interface) -> Vec<[Option<Slot>; 4]> {
    let top = interface
        .variables
        .iter()
        .map(|v| v.vr as usize + 1)
        .max()
        .unwrap_or(0);
    let mut table = vec![[None; 4]; top];
    for var in interface.variables {
        let real = var.ty.base() == BaseType::Real;
        let position = |list: &[u32]| list.iter().position(|&r| r == var.vr).filter(|_| real);
        let role = match (position(interface.states), position(interface.derivatives)) {
            _ if var.causality == Causality::Independent => Role::Independent,
            (Some(i), _) => Role::State(i),
            (_, Some(i)) => Role::Derivative(i),
            _ => Role::Block,
        };
        table[var.vr as usize][var.ty.base() as usize] = Some(Slot { var, role });
    }
    table
}

/// Scratch vectors, sized once at instantiation so that no evaluation allocates.
#[derive(Debug, Clone)]
pub(super) struct Scratch {
    pub dx: Vec<f64>,
    pub seed_x: Vec<f64>,
    pub seed_u: Vec<f64>,
    pub d_der: Vec<f64>,
    /// The state at the start of an fmi2DoStep, to go back to if the step is refused.
    pub x_start: Vec<f64>,
}

impl Scratch {
    fn new(interface: &Interface) -> Self {
        let nx = interface.states.len();
        Scratch {
            dx: vec![0.0; nx],
            seed_x: vec![0.0; nx],
            seed_u: vec![0.0; interface.inputs.len()],
            d_der: vec![0.0; nx],
            x_start: vec![0.0; nx],
        }
    }
}

pub struct Instance {
    pub name: String,
    pub kind: Kind,
    pub(super) interface: &'static Interface,
    pub(super) create: fn(&'static Interface) -> Box<dyn Block>,
    pub(super) block: Box<dyn Block>,
    pub(super) clock: Clock,
    /// The continuous states, in the order of `Interface::states`.
    pub(super) x: Vec<f64>,
    /// The Co-Simulation stepper (unused in Model Exchange).
    pub(super) solver: Dopri5,
    pub(super) scratch: Scratch,
    /// Why the last fmi2DoStep stopped short, if it did: every later error names it.
    pub(super) stopped: Option<String>,
    /// The validity rules the state broke at the last accepted point: a rule is reported when
    /// it enters this set, and again only after it has left it.
    pub(super) breached: Breaches,
    /// Model Exchange: the hard rules fmi2GetDerivatives last refused a state for (reported
    /// once while they last, however often a solver retries).
    pub(super) discarded: Breaches,
    pub state: State,
    logger: Logger,
    categories: Vec<bool>,
    /// Whether logCalls is on, kept beside `categories` so the per-call check is one load.
    calls_on: bool,
    /// The variables by value reference and base type: fmi2Get/SetXXX look each one up.
    by_vr: Vec<[Option<Slot>; 4]>,
    /// FMU states by handle; a handle is the address of its boxed snapshot, so no two live
    /// states of any instances in the process share one.
    pub(super) snapshots: HashMap<usize, Box<super::fmu_state::Snapshot>>,
    /// Test builds only: make the next call panic (see `exports::flexarm_test_panic_on_next_call`).
    #[cfg(feature = "test-hooks")]
    pub panic_on_next_call: bool,
}

impl Instance {
    pub fn new(
        name: &str,
        kind: Kind,
        interface: &'static Interface,
        create: fn(&'static Interface) -> Box<dyn Block>,
        logger: Logger,
        logging_on: bool,
    ) -> Self {
        let block = create(interface);
        let mut x = vec![0.0; interface.states.len()];
        block.start_states(&mut x);
        Instance {
            name: name.to_owned(),
            kind,
            interface,
            create,
            block,
            clock: Clock::new(interface),
            x,
            solver: Dopri5::new(interface.states.len()),
            scratch: Scratch::new(interface),
            stopped: None,
            breached: Breaches::NONE,
            discarded: Breaches::NONE,
            state: State::Instantiated,
            logger,
            categories: vec![logging_on; interface.log_categories.len()],
            calls_on: logging_on && interface.log_categories.contains(&"logCalls"),
            by_vr: index_by_reference(interface),
            snapshots: HashMap::new(),
            #[cfg(feature = "test-hooks")]
            panic_on_next_call: false,
        }
    }

    pub fn interface(&self) -> &'static Interface {
        self.interface
    }

    fn category_on(&self, name: &str) -> bool {
        let i = self
            .interface
            .log_categories
            .iter()
            .position(|c| *c == name);
        i.is_some_and(|i| self.categories[i])
    }

    /// Errors and fatal errors always reach the logger (FMI 2.0 2.1.3: "Function logger was
    /// called"); warnings, discards and call traces only when their category is on.
    pub fn log(&self, status: Status, message: &str) {
        let category = match status {
            Status::Ok | Status::Pending => "logCalls",
            Status::Warning => "logStatusWarning",
            Status::Discard => "logStatusDiscard",
            Status::Error => "logStatusError",
            Status::Fatal => "logStatusFatal",
        };
        if status >= Status::Error || self.category_on(category) {
            (self.logger)(status, category, message);
        }
    }

    /// Logged whatever the categories say: what an importer must see at the default settings
    /// (a step that could not be finished, and why).
    pub fn report(&self, status: Status, message: &str) {
        let category = match status {
            Status::Warning => "logStatusWarning",
            Status::Discard => "logStatusDiscard",
            _ => return self.log(status, message),
        };
        (self.logger)(status, category, message);
    }

    /// At an accepted point (a communication point, a completed integrator step): each soft
    /// rule the state has just entered is logged at any logging setting, with logger status
    /// fmi2Warning and the rule's name; the call itself goes on with fmi2OK, because several
    /// importers (OMSimulator, PyFMI) stop at a returned fmi2Warning. A rule that has been left
    /// is noted under logStatusWarning (status fmi2OK) when that category is on, and is reported
    /// again when it is entered again. The hard rules are the caller's: it refuses the state.
    pub(super) fn record_validity(&mut self, f: Func) {
        let now = self.block.breaches(self.clock.time, &self.x);
        if now == self.breached {
            return;
        }
        let t = self.clock.time;
        let rules = self.block.validity_rules();
        for rule in now.minus(self.breached).iter() {
            if rules[rule].severity == Severity::Soft {
                let why = self.block.explain_breach(rule, &self.x);
                let name = rules[rule].name;
                self.report(
                    Status::Warning,
                    &format!("{}: at t = {t}, the state entered the soft validity breach {name} (the run goes on): {why}", f.name()),
                );
            }
        }
        if self.category_on("logStatusWarning") {
            for rule in self.breached.minus(now).iter() {
                let name = rules[rule].name;
                (self.logger)(
                    Status::Ok,
                    "logStatusWarning",
                    &format!(
                        "{}: at t = {t}, the state left the validity breach {name}",
                        f.name()
                    ),
                );
            }
        }
        self.breached = now;
    }

    /// The hard rules the state `x` breaks, each named and explained, or None inside them.
    pub(super) fn hard_breach_message(&self, x: &[f64]) -> Option<String> {
        let hard = self.block.hard_breaches(x);
        if hard.is_empty() {
            return None;
        }
        let rules = self.block.validity_rules();
        let each: Vec<String> = hard
            .iter()
            .map(|r| format!("{} ({})", rules[r].name, self.block.explain_breach(r, x)))
            .collect();
        Some(format!("the hard validity limit {}", each.join("; ")))
    }

    /// The logCalls category: every call that reached the instance, with its status.
    pub fn trace(&self, f: Func, status: Status) {
        if self.calls_on {
            (self.logger)(
                Status::Ok,
                "logCalls",
                &format!("{} -> fmi2{status:?}", f.name()),
            );
        }
    }

    /// Reports a broken rule: fmi2Error, and the instance enters the Error state (2.1.3).
    pub fn fail(&mut self, f: Func, message: &str) -> Status {
        match &self.stopped {
            Some(why) => self.log(Status::Error, &format!("{}: {message} ({why})", f.name())),
            None => self.log(Status::Error, &format!("{}: {message}", f.name())),
        }
        if self.state != State::Fatal {
            self.state = State::Error;
        }
        Status::Error
    }

    pub fn fatal(&mut self, f: Func, message: &str) -> Status {
        self.log(Status::Fatal, &format!("{}: {message}", f.name()));
        self.state = State::Fatal;
        Status::Fatal
    }

    /// The call-order check every function starts with.
    pub fn enter(&mut self, f: Func) -> Result<(), Status> {
        if f.allowed_in(self.kind, self.state) {
            Ok(())
        } else if self.state == State::Fatal {
            // Nothing may be called after fmi2Fatal; stay fatal.
            self.log(
                Status::Fatal,
                &format!(
                    "{}: illegal call sequence: the instance is in state Fatal",
                    f.name()
                ),
            );
            Err(Status::Fatal)
        } else if let Some(kind) = f.only_for().filter(|&k| k != self.kind) {
            let (theirs, ours) = (kind.name(), self.kind.name());
            Err(self.fail(
                f,
                &format!("illegal call sequence: a {theirs} function, and this instance was instantiated for {ours}"),
            ))
        } else {
            let state = self.state.name();
            Err(self.fail(
                f,
                &format!("illegal call sequence: not allowed in state {state}"),
            ))
        }
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Status {
        let mut flags = self.categories.clone();
        if categories.is_empty() {
            flags.iter_mut().for_each(|c| *c = on);
        }
        for name in categories {
            match self.interface.log_categories.iter().position(|c| c == name) {
                Some(i) => flags[i] = on,
                None => {
                    let known = self.interface.log_categories.join(", ");
                    return self.fail(
                        Func::SetDebugLogging,
                        &format!("unknown log category \"{name}\" (the modelDescription declares {known})"),
                    );
                }
            }
        }
        self.categories = flags;
        self.calls_on = self.category_on("logCalls");
        Status::Ok
    }

    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Status {
        let f = Func::SetupExperiment;
        if !start.is_finite() {
            return self.fail(f, &format!("startTime = {start} must be finite"));
        }
        if let Some(tol) = tolerance {
            if !(tol.is_finite() && tol > 0.0 && tol < 1.0) {
                return self.fail(f, &format!("tolerance = {tol} must lie in (0, 1)"));
            }
        }
        if let Some(stop) = stop {
            if !(stop.is_finite() && stop >= start) {
                return self.fail(
                    f,
                    &format!("stopTime = {stop} must be finite and >= startTime = {start}"),
                );
            }
        }
        self.clock.tolerance = tolerance.unwrap_or(self.interface.default_tolerance);
        self.clock.start_time = start;
        self.clock.stop_time = stop;
        self.clock.time = start;
        self.clock.last_successful_time = start;
        self.clock.experiment_set = true;
        Status::Ok
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        if !self.clock.experiment_set {
            // 2.1.5: "fmi2SetupExperiment must be called at least once before".
            return self.fail(
                Func::EnterInitializationMode,
                "illegal call sequence: fmi2SetupExperiment must be called before fmi2EnterInitializationMode",
            );
        }
        self.state = State::InitializationMode;
        Status::Ok
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        match self.block.exit_initialization() {
            Ok(()) => {
                self.block.start_states(&mut self.x);
                self.clock.last_successful_time = self.clock.time;
                // 3.2.3: Model Exchange goes on in Event Mode; 4.2.4: Co-Simulation steps next.
                self.state = match self.kind {
                    Kind::ModelExchange => State::EventMode,
                    Kind::CoSimulation => State::StepComplete,
                };
                Status::Ok
            }
            Err(why) => self.fail(Func::ExitInitializationMode, &why),
        }
    }

    pub fn terminate(&mut self) -> Status {
        self.state = State::Terminated;
        Status::Ok
    }

    pub fn reset(&mut self) -> Status {
        self.block = (self.create)(self.interface);
        self.clock = Clock::new(self.interface);
        self.block.start_states(&mut self.x);
        self.solver.h_next = 0.0;
        self.stopped = None;
        self.breached = Breaches::NONE;
        self.discarded = Breaches::NONE;
        self.state = State::Instantiated;
        Status::Ok
    }

    /// The numbered cells of the tables in 3.2.3 and 4.2.4, for one variable.
    fn may_set(&self, v: &Variable) -> bool {
        let not_constant = v.variability != Variability::Constant;
        match self.state {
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
                    || (v.causality == Causality::Parameter
                        && v.variability == Variability::Tunable)
            }
            // 3.2.3 cell 5: continuous inputs (and the states: `set_real_with_states`).
            State::ContinuousTimeMode => {
                v.causality == Causality::Input && v.variability == Variability::Continuous
            }
            _ => false,
        }
    }

    pub(super) fn slot(&mut self, f: Func, base: BaseType, vr: u32) -> Result<Slot, Status> {
        let found = self
            .by_vr
            .get(vr as usize)
            .and_then(|slots| slots[base as usize]);
        match found {
            Some(v) => Ok(v),
            None => {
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
                Err(self.fail(f, &msg))
            }
        }
    }

    /// Every variable may be read wherever fmi2GetXXX is allowed, Initialization Mode included:
    /// 4.2.4 promises only outputs there, but engines (libcosim's default observers) read all
    /// variables at that point and abort on an error, and every value is defined by then.
    /// The role of a Real variable, without reporting anything.
    pub(super) fn slot_quiet(&self, vr: u32) -> Option<Role> {
        let slot = self.by_vr.get(vr as usize)?[BaseType::Real as usize]?;
        Some(slot.role)
    }

    fn check_get(&mut self, f: Func, base: BaseType, vr: u32) -> Result<Slot, Status> {
        self.slot(f, base, vr)
    }

    fn check_set(&mut self, f: Func, base: BaseType, vr: u32) -> Result<&'static Variable, Status> {
        let v = self.slot(f, base, vr)?.var;
        if !self.may_set(v) {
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
            return Err(self.fail(f, &format!("{} {what} (state {state})", v.name)));
        }
        Ok(v)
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
        self.set_values(
            Func::SetReal,
            BaseType::Real,
            vrs,
            values,
            |m, vr, x| m.check_real(vr, x),
            |m, vr, x| m.set_real(vr, x),
        )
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

    /// fmi2SetReal/Integer: every reference and value is checked before any is set, so a call
    /// that breaks a rule sets nothing; a value the model discards leaves the others set.
    fn set_values<T: Copy>(
        &mut self,
        f: Func,
        base: BaseType,
        vrs: &[u32],
        values: &[T],
        check: fn(&dyn Block, u32, T) -> Result<(), Rejection>,
        set: fn(&mut dyn Block, u32, T) -> Result<(), Rejection>,
    ) -> Status {
        for &vr in vrs {
            if let Err(s) = self.check_set(f, base, vr) {
                return s;
            }
        }
        for (&vr, &x) in vrs.iter().zip(values) {
            if let Err(Rejection::Error(msg)) = check(self.block.as_ref(), vr, x) {
                return self.fail(f, &msg);
            }
        }
        let mut worst = Status::Ok;
        for (&vr, &x) in vrs.iter().zip(values) {
            if let Err(r) = set(self.block.as_mut(), vr, x) {
                let v = self.interface.find(base, vr).expect("checked above");
                let s = self.rejected(f, v, r);
                if s >= Status::Error {
                    return s;
                }
                worst = worst.max(s);
            }
        }
        if matches!(self.state, State::Instantiated | State::InitializationMode) {
            // Until initialization ends, the states are the ones the parameters start from.
            self.block.start_states(&mut self.x);
        }
        worst
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        self.set_values(
            Func::SetInteger,
            BaseType::Integer,
            vrs,
            values,
            |m, vr, x| m.check_integer(vr, x),
            |m, vr, x| m.set_integer(vr, x),
        )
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
        self.set_values(
            Func::SetBoolean,
            BaseType::Boolean,
            vrs,
            values,
            |_, _, _| Ok(()),
            |m, vr, x| m.set_boolean(vr, x != 0),
        )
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
