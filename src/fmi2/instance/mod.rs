//! One FMU instance, safe: the clock, the continuous state x, the state machine, logging, and
//! the life cycle (instantiate, set up, initialize, terminate, reset). Its variables' get and set
//! are in `variables.rs`, the Model Exchange functions in `me.rs`, the Co-Simulation stepper in
//! `cs.rs`, directional derivatives (both interfaces) in `derivatives.rs`, FMU states in
//! `fmu_state.rs`. The C boundary (`fmi2::exports`) only turns pointers into slices and calls in.

mod cs;
mod derivatives;
mod fmu_state;
mod me;
mod variables;

pub use me::EventInfo;

use super::state::{Func, Kind, State, ALL_STATES};
use crate::block::{Block, Breaches};
use crate::integrator::Dopri5;
use crate::interface::{BaseType, Causality, Interface, Variable};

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

pub use crate::fmi_common::cosim::TIME_MATCH_TOLERANCE;
use crate::fmi_common::fmu_state::Handles;
use crate::fmi_common::{validity, Clock};

/// What a variable is to the layer: the independent variable and the continuous states and
/// their derivatives are the layer's own; everything else is the model's.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Role {
    Independent,
    State(usize),
    Derivative(usize),
    Block,
}

#[derive(Debug, Clone, Copy)]
struct Slot {
    pub var: &'static Variable,
    pub role: Role,
    /// Bit `s` set: the variable may be set in state s (`variables::settable_in`), so the
    /// check of each value set is one load.
    pub settable: u16,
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
        let settable = ALL_STATES
            .iter()
            .filter(|&&s| variables::settable_in(var, s))
            .fold(0, |bits, &s| bits | 1 << s as u16);
        table[var.vr as usize][var.ty.base() as usize] = Some(Slot {
            var,
            role,
            settable,
        });
    }
    table
}

/// Scratch vectors, sized once at instantiation so that no evaluation allocates.
#[derive(Debug, Clone)]
struct Scratch {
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
    interface: &'static Interface,
    create: fn(&'static Interface) -> Box<dyn Block>,
    block: Box<dyn Block>,
    clock: Clock,
    /// Whether fmi2SetupExperiment was called (its tolerance and stop time are the clock's).
    experiment_set: bool,
    /// The continuous states, in the order of `Interface::states`.
    x: Vec<f64>,
    /// The Co-Simulation stepper (unused in Model Exchange).
    solver: Dopri5,
    scratch: Scratch,
    /// Why the last fmi2DoStep stopped short, if it did: every later error names it.
    stopped: Option<String>,
    /// The validity rules the state broke at the last accepted point: a rule is reported when
    /// it enters this set, and again only after it has left it.
    breached: Breaches,
    /// Model Exchange: the hard rules fmi2GetDerivatives last refused a state for (reported
    /// once while they last, however often a solver retries).
    discarded: Breaches,
    pub state: State,
    logger: Logger,
    categories: Vec<bool>,
    /// Whether logCalls is on, kept beside `categories` so the per-call check is one load.
    calls_on: bool,
    /// The variables by value reference and base type: fmi2Get/SetXXX look each one up.
    by_vr: Vec<[Option<Slot>; 4]>,
    /// FMU states by handle; a handle is the address of its boxed snapshot, so no two live
    /// states of any instances in the process share one.
    snapshots: Handles<fmu_state::Snapshot>,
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
            clock: Clock::new(interface.default_tolerance),
            experiment_set: false,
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
            snapshots: Handles::default(),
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
    /// again when it is entered again. The hard rules are the caller's: it refuses the state,
    /// and calls this only at a state inside every hard limit.
    fn record_validity(&mut self, f: Func) {
        let (t, block) = (self.clock.time, self.block.as_mut());
        let now = block.breaches_inside_hard(t, &self.x);
        if now == self.breached {
            return;
        }
        let Some(change) = validity::change_to(block, t, &self.x, self.breached, now, f.name())
        else {
            return;
        };
        for message in &change.entered {
            self.report(Status::Warning, message);
        }
        if self.category_on("logStatusWarning") {
            for message in &change.left {
                (self.logger)(Status::Ok, "logStatusWarning", message);
            }
        }
        self.breached = change.now;
    }

    /// The logCalls category: every call that reached the instance, with its status.
    #[inline]
    pub fn trace(&self, f: Func, status: Status) {
        if self.calls_on {
            self.log_call(f, status);
        }
    }

    #[cold]
    fn log_call(&self, f: Func, status: Status) {
        (self.logger)(
            Status::Ok,
            "logCalls",
            &format!("{} -> fmi2{status:?}", f.name()),
        );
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
    #[inline]
    pub fn enter(&mut self, f: Func) -> Result<(), Status> {
        if f.allowed_in(self.kind, self.state) {
            Ok(())
        } else {
            Err(self.refuse(f))
        }
    }

    /// Why `f` may not be called now, reported: the status the call returns.
    #[cold]
    fn refuse(&mut self, f: Func) -> Status {
        if self.state == State::Fatal {
            // Nothing may be called after fmi2Fatal; stay fatal.
            self.log(
                Status::Fatal,
                &format!(
                    "{}: illegal call sequence: the instance is in state Fatal",
                    f.name()
                ),
            );
            Status::Fatal
        } else if let Some(kind) = f.only_for().filter(|&k| k != self.kind) {
            let (theirs, ours) = (kind.name(), self.kind.name());
            self.fail(
                f,
                &format!("illegal call sequence: a {theirs} function, and this instance was instantiated for {ours}"),
            )
        } else {
            let state = self.state.name();
            self.fail(
                f,
                &format!("illegal call sequence: not allowed in state {state}"),
            )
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
        self.experiment_set = true;
        Status::Ok
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        if !self.experiment_set {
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
        self.clock = Clock::new(self.interface.default_tolerance);
        self.experiment_set = false;
        self.block.start_states(&mut self.x);
        self.solver.h_next = 0.0;
        self.stopped = None;
        self.breached = Breaches::NONE;
        self.discarded = Breaches::NONE;
        self.state = State::Instantiated;
        Status::Ok
    }
}
