//! One FMI 3.0 instance, safe: the structural parameter n_modes and the model of that many
//! modes, the clock, the continuous state x, the state machine, argument and access checks,
//! logging. The model is the FMI 2.0 FMUs' (`blocks::with_modes(n)`): an array element of the
//! FMI 3.0 description is the member of its family in the N-mode variant, so the same value
//! references reach the same physics. Model Exchange, Co-Simulation, derivatives (both
//! interfaces) and FMU states are in `me.rs`, `cs.rs`, `derivatives.rs` and `fmu_state.rs`; the C
//! boundary is `fmi3::exports`.

mod cs;
mod derivatives;
mod fmu_state;
mod me;

pub use cs::StepResult;
pub use derivatives::{Dependency, DEPENDENT};
pub use me::DiscreteUpdate;

use super::interface::{Fmi3Causality, Fmi3Interface, Fmi3Type, Fmi3Variable};
use super::state::{Func, Kind, State, VType, ALL_STATES};
use crate::block::{Block, Breaches, Rejection};
use crate::fmi_common::fmu_state::Handles;
use crate::fmi_common::{validity, Clock};
use crate::integrator::Dopri5;
use crate::interface::{Initial, Interface, Variability};
use std::collections::HashMap;

#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
}

/// The importer's logger, wrapped by the boundary: (status, category, message).
pub type Logger = Box<dyn Fn(Status, &str, &str) + Send>;

/// The importer's fmi3IntermediateUpdateCallback, called with intermediateUpdateTime (the C
/// boundary fills in the flags).
pub type IntermediateUpdate = Box<dyn Fn(f64) + Send>;

/// What one element is to the layer.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Role {
    Independent,
    State(usize),
    Derivative(usize),
    /// The n_modes structural parameter.
    Structural,
    Block,
}

/// The model of one n_modes and everything sized by it, built at instantiation and whenever
/// fmi3ExitConfigurationMode changes n_modes; nothing in it is allocated per call.
struct Core {
    pub n: usize,
    /// The FMI 2.0 description of the N-mode variant: the model's value references.
    pub variant: &'static Interface,
    pub create: fn(&'static Interface) -> Box<dyn Block>,
    pub block: Box<dyn Block>,
    pub x: Vec<f64>,
    pub solver: Dopri5,
    /// Per FMI 3.0 variable (in the description's order): the variant's value references of
    /// its elements (one for a scalar).
    pub elements: Vec<Vec<u32>>,
    /// Per element of `elements`: its role.
    pub roles: Vec<Vec<Role>>,
    /// The variant's value reference -> (FMI 3.0 variable index, element index from 0).
    pub owner: HashMap<u32, (usize, usize)>,
    /// Per FMI 3.0 variable: what every get and set asks of it, in one load.
    slots: Vec<Slot>,
    /// The slots by value reference, for the references under `VrTable::DENSE_LIMIT` (an
    /// entry of no variable has no type); a larger one is found through `Instance::by_vr`.
    dense: Vec<Slot>,
    /// `elements` and `roles` flattened, each variable's run at its slot's `start`: apart, so
    /// that a run of references is a slice the model's batch setter takes.
    flat_vrs: Vec<u32>,
    flat_roles: Vec<Role>,
    pub dx: Vec<f64>,
    pub seed_x: Vec<f64>,
    pub seed_u: Vec<f64>,
    pub d_der: Vec<f64>,
    /// fmi3GetAdjointDerivative's unit seed and Jacobian column, kept so that the call does not
    /// allocate once they have grown to the largest request.
    pub adjoint_unit: Vec<f64>,
    pub adjoint_column: Vec<f64>,
    /// The state at the start of an fmi3DoStep, to go back to if the step is refused.
    pub x_start: Vec<f64>,
}

impl Core {
    pub fn new(iface: &'static Fmi3Interface, n: usize) -> Core {
        let pair = crate::blocks::with_modes(n).expect("n_modes is checked against its range");
        let registered = pair
            .iter()
            .find(|r| {
                r.interface.model_identifier == format!("{}_{n}modes", iface.model_identifier)
            })
            .copied()
            .expect("every FMI 3.0 FMU has its FMI 2.0 variants");
        let variant = registered.interface;
        let model = (registered.create)(variant);
        Core::with_block(iface, n, variant, registered.create, model)
    }

    fn with_block(
        iface: &'static Fmi3Interface,
        n: usize,
        variant: &'static Interface,
        create: fn(&'static Interface) -> Box<dyn Block>,
        block: Box<dyn Block>,
    ) -> Core {
        let mut elements = Vec::with_capacity(iface.variables.len());
        let mut roles: Vec<Vec<Role>> = Vec::with_capacity(iface.variables.len());
        let mut owner = HashMap::new();
        for (k, v) in iface.variables.iter().enumerate() {
            let refs: Vec<u32> = match (v.causality, v.pattern) {
                (Fmi3Causality::StructuralParameter, _) => vec![v.vr],
                (_, None) => vec![v.vr],
                (_, Some(pattern)) => (1..=n)
                    .map(|j| {
                        let name = pattern.replace('#', &j.to_string());
                        variant
                            .by_name(&name)
                            .unwrap_or_else(|| panic!("the {n}-mode variant declares {name}"))
                            .vr
                    })
                    .collect(),
            };
            let role_of = |vr: u32| -> Role {
                let real = v.ty == Fmi3Type::Float64;
                match v.causality {
                    Fmi3Causality::StructuralParameter => Role::Structural,
                    Fmi3Causality::Independent => Role::Independent,
                    _ if real => match (
                        variant.states.iter().position(|&r| r == vr),
                        variant.derivatives.iter().position(|&r| r == vr),
                    ) {
                        (Some(i), _) => Role::State(i),
                        (_, Some(i)) => Role::Derivative(i),
                        _ => Role::Block,
                    },
                    _ => Role::Block,
                }
            };
            roles.push(refs.iter().map(|&r| role_of(r)).collect());
            if v.causality != Fmi3Causality::StructuralParameter {
                for (e, &r) in refs.iter().enumerate() {
                    owner.insert(r, (k, e));
                }
            }
            elements.push(refs);
        }
        let mut slots = Vec::with_capacity(iface.variables.len());
        let (mut flat_vrs, mut flat_roles) = (Vec::new(), Vec::new());
        for (k, v) in iface.variables.iter().enumerate() {
            let mask = |ok: fn(&Fmi3Variable, State) -> bool| {
                ALL_STATES
                    .iter()
                    .filter(|&&s| ok(v, s))
                    .fold(0u8, |m, &s| m | state_bit(s))
            };
            // Consecutive states, read as one run of x.
            let states = match roles[k].first() {
                Some(&Role::State(j))
                    if (0..roles[k].len()).all(|e| roles[k][e] == Role::State(j + e)) =>
                {
                    j as u32
                }
                _ => Slot::NO_STATES,
            };
            let len = elements[k].len() as u32;
            slots.push(Slot {
                code: len << 8 | Slot::type_code(vtype_of(v.ty)),
                k: k as u32,
                start: flat_vrs.len() as u32,
                states,
                blocks: roles[k].iter().all(|&r| r == Role::Block),
                own: elements[k] == [v.vr],
                settable: Slot::key(v.ty, mask(settable_in)),
                readable: Slot::key(v.ty, mask(readable_in)),
            });
            flat_vrs.extend_from_slice(&elements[k]);
            flat_roles.extend_from_slice(&roles[k]);
        }
        let mut dense = Vec::new();
        for (k, v) in iface.variables.iter().enumerate() {
            if v.vr < VrTable::DENSE_LIMIT {
                let i = v.vr as usize;
                if dense.len() <= i {
                    dense.resize(i + 1, Slot::NONE);
                }
                // A later variable of the same reference wins, as in `VrTable`.
                dense[i] = slots[k];
            }
        }
        let nx = variant.states.len();
        let mut x = vec![0.0; nx];
        block.start_states(&mut x);
        Core {
            n,
            variant,
            create,
            block,
            x,
            solver: Dopri5::new(nx),
            elements,
            roles,
            owner,
            slots,
            dense,
            flat_vrs,
            flat_roles,
            dx: vec![0.0; nx],
            seed_x: vec![0.0; nx],
            seed_u: vec![0.0; variant.inputs.len()],
            d_der: vec![0.0; nx],
            adjoint_unit: Vec::new(),
            adjoint_column: Vec::new(),
            x_start: vec![0.0; nx],
        }
    }

    /// The same core with another model (an FMU state of the same n_modes).
    pub fn replace_block(&mut self, block: Box<dyn Block>) {
        self.block = block;
    }

    pub fn rebuild_with(iface: &'static Fmi3Interface, n: usize, block: Box<dyn Block>) -> Core {
        let fresh = Core::new(iface, n);
        Core::with_block(iface, n, fresh.variant, fresh.create, block)
    }
}

pub struct Instance {
    pub name: String,
    pub kind: Kind,
    iface: &'static Fmi3Interface,
    /// Co-Simulation with eventModeUsed: Event Mode between steps.
    event_mode: bool,
    core: Core,
    /// n_modes as set in Configuration Mode, applied by fmi3ExitConfigurationMode.
    n_pending: usize,
    clock: Clock,
    /// The validity rules the state broke at the last accepted point: a rule is reported when
    /// it enters this set, and again only after it has left it.
    breached: Breaches,
    /// Model Exchange: the hard rules fmi3GetContinuousStateDerivatives last refused a state
    /// for (reported once while they last, however often a solver retries).
    discarded: Breaches,
    pub state: State,
    logger: Logger,
    categories: Vec<bool>,
    calls_on: bool,
    /// FMI 3.0 value reference -> index of its variable.
    by_vr: VrTable,
    snapshots: Handles<fmu_state::Snapshot>,
    /// Co-Simulation: the importer's intermediate update callback, if it gave one.
    intermediate_update: Option<IntermediateUpdate>,
    /// The last intermediateUpdateTime given with intermediateStepFinished = true: 4.2.2 forbids
    /// an earlier one after it, which a step refused and taken again would give.
    finished_until: f64,
    #[cfg(feature = "test-hooks")]
    pub panic_on_next_call: bool,
}

/// The variables' indices by value reference in a table indexed by the reference: every get and
/// set looks one up per reference, and a hashed map made those lookups half of an FMI 3.0 plant
/// step. The value references the descriptions generate are small (under a thousand); a larger
/// one is looked up in the sorted list instead, so any reference works.
#[derive(Debug, Clone)]
struct VrTable {
    dense: Vec<usize>,
    sparse: Vec<(u32, usize)>,
}

impl VrTable {
    const DENSE_LIMIT: u32 = 1 << 14;
    const NONE: usize = usize::MAX;

    fn new(vrs: impl Iterator<Item = u32>) -> VrTable {
        let mut t = VrTable {
            dense: Vec::new(),
            sparse: Vec::new(),
        };
        for (k, vr) in vrs.enumerate() {
            if vr < Self::DENSE_LIMIT {
                let i = vr as usize;
                if t.dense.len() <= i {
                    t.dense.resize(i + 1, Self::NONE);
                }
                t.dense[i] = k;
            } else {
                // A later variable of the same reference wins, as a map collected in order keeps.
                t.sparse.retain(|&(r, _)| r != vr);
                t.sparse.push((vr, k));
            }
        }
        t.sparse.sort_unstable();
        t
    }

    #[inline]
    fn get(&self, vr: &u32) -> Option<&usize> {
        if *vr < Self::DENSE_LIMIT {
            self.dense.get(*vr as usize).filter(|&&k| k != Self::NONE)
        } else {
            self.sparse
                .binary_search_by_key(vr, |&(r, _)| r)
                .ok()
                .map(|i| &self.sparse[i].1)
        }
    }
}

impl std::ops::Index<&u32> for VrTable {
    type Output = usize;

    #[inline]
    fn index(&self, vr: &u32) -> &usize {
        self.get(vr).expect("a value reference checked before")
    }
}

/// One FMI 3.0 variable as the get and set paths see it: its type, its elements' run in
/// `Core::flat_vrs` and `flat_roles`, and the states (bit `state_bit`) in which it may be set
/// and has a value.
#[derive(Debug, Clone, Copy)]
struct Slot {
    /// `type_code` of its type in the low byte (0: no variable has this reference), the number
    /// of its elements above.
    code: u32,
    /// The variable's index in the description.
    k: u32,
    start: u32,
    /// Elements that are the states x[j], x[j + 1], ...: j (else `NO_STATES`).
    states: u32,
    /// Every element is the model's (`Role::Block`).
    blocks: bool,
    /// One element, whose value reference in the model is the variable's own (a scalar; not an
    /// array of one element, whose element has the N-mode variant's reference).
    own: bool,
    /// `type_code` above the states it may be set in (`key`).
    settable: u16,
    /// `type_code` above the states it has a value in.
    readable: u16,
}

impl Slot {
    const NO_STATES: u32 = u32::MAX;
    const NONE: Slot = Slot {
        code: 0,
        k: 0,
        start: 0,
        states: Slot::NO_STATES,
        blocks: false,
        own: false,
        settable: 0,
        readable: 0,
    };

    #[inline(always)]
    fn type_code(t: VType) -> u32 {
        t as u32 + 1
    }

    fn key(t: Fmi3Type, states: u8) -> u16 {
        (Slot::type_code(vtype_of(t)) as u16) << 8 | states as u16
    }

    /// Whether a key says type `t` and holds state bit `bit`, in one comparison.
    #[inline(always)]
    fn admits(key: u16, t: VType, bit: u8) -> bool {
        let want = (Slot::type_code(t) as u16) << 8 | bit as u16;
        key & (0xff00 | bit as u16) == want
    }

    #[inline(always)]
    fn len(&self) -> usize {
        (self.code >> 8) as usize
    }
}

#[inline(always)]
fn state_bit(s: State) -> u8 {
    1 << s as u8
}

/// Whether `v` may be set in state `s` (the tables of 2.3); `Instance::may_set` says why not.
fn settable_in(v: &Fmi3Variable, s: State) -> bool {
    use Fmi3Causality as C;
    let structural = v.causality == C::StructuralParameter;
    let calculated = matches!(
        v.causality,
        C::Output | C::Local | C::CalculatedParameter | C::Independent
    );
    if calculated {
        return false;
    }
    match s {
        State::Instantiated => !structural && v.variability != Variability::Constant,
        State::ConfigurationMode => structural,
        State::InitializationMode => {
            !structural
                && (v.causality == C::Input
                    || (v.variability != Variability::Constant && v.initial == Initial::Exact))
        }
        State::EventMode | State::StepMode => {
            v.causality == C::Input
                || (v.causality == C::Parameter && v.variability == Variability::Tunable)
        }
        State::ContinuousTimeMode => {
            v.causality == C::Input && v.variability == Variability::Continuous
        }
        _ => false,
    }
}

/// Before Initialization Mode only the values an importer can set have a value (their start
/// values, 2.3 Instantiated: "Get variable start values").
fn readable_in(v: &Fmi3Variable, s: State) -> bool {
    let before = matches!(s, State::Instantiated | State::ConfigurationMode);
    let has_start = matches!(
        v.causality,
        Fmi3Causality::Parameter
            | Fmi3Causality::Input
            | Fmi3Causality::StructuralParameter
            | Fmi3Causality::Independent
    );
    !before || has_start
}

fn vtype_of(t: Fmi3Type) -> VType {
    match t {
        Fmi3Type::Float64 => VType::Float64,
        Fmi3Type::Int32 => VType::Int32,
        Fmi3Type::UInt64 => VType::UInt64,
        Fmi3Type::Boolean => VType::Boolean,
        Fmi3Type::String => VType::String,
    }
}

impl Instance {
    pub fn new(
        name: &str,
        kind: Kind,
        iface: &'static Fmi3Interface,
        event_mode: bool,
        logger: Logger,
        logging_on: bool,
        intermediate_update: Option<IntermediateUpdate>,
    ) -> Self {
        let core = Core::new(iface, iface.n_modes_start);
        let categories = core.variant.log_categories;
        Instance {
            name: name.to_owned(),
            kind,
            iface,
            event_mode,
            n_pending: core.n,
            clock: Clock::new(core.variant.default_tolerance),
            breached: Breaches::NONE,
            discarded: Breaches::NONE,
            state: State::Instantiated,
            logger,
            categories: vec![logging_on; categories.len()],
            calls_on: logging_on && categories.contains(&"logCalls"),
            by_vr: VrTable::new(iface.variables.iter().map(|v| v.vr)),
            snapshots: Handles::default(),
            intermediate_update,
            finished_until: f64::NEG_INFINITY,
            core,
            #[cfg(feature = "test-hooks")]
            panic_on_next_call: false,
        }
    }

    pub fn interface(&self) -> &'static Fmi3Interface {
        self.iface
    }

    pub fn n_modes(&self) -> usize {
        self.core.n
    }

    fn category_on(&self, name: &str) -> bool {
        let cats = self.core.variant.log_categories;
        cats.iter()
            .position(|c| *c == name)
            .is_some_and(|i| self.categories[i])
    }

    /// A message reaches the logger only when its category is on: with loggingOn = false the
    /// FMU must not call logMessage at all (2.3, fmi3Instantiate), errors included.
    pub fn log(&self, status: Status, message: &str) {
        let category = match status {
            Status::Ok => "logCalls",
            Status::Warning => "logStatusWarning",
            Status::Discard => "logStatusDiscard",
            Status::Error => "logStatusError",
            Status::Fatal => "logStatusFatal",
        };
        if self.category_on(category) {
            (self.logger)(status, category, message);
        }
    }

    /// After every call: one comparison when the trace is off (the importer's default).
    #[inline]
    pub fn trace(&self, f: Func, status: Status) {
        if self.calls_on {
            self.trace_call(f, status);
        }
    }

    #[cold]
    #[inline(never)]
    fn trace_call(&self, f: Func, status: Status) {
        (self.logger)(
            Status::Ok,
            "logCalls",
            &format!("{} -> fmi3{status:?}", f.name()),
        );
    }

    /// A broken rule: fmi3Error, and the instance enters Terminated (2.3).
    pub fn fail(&mut self, f: Func, message: &str) -> Status {
        self.log(Status::Error, &format!("{}: {message}", f.name()));
        if self.state != State::Fatal {
            self.state = State::Terminated;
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
        if f.allowed(self.kind, self.event_mode, self.state) {
            return Ok(());
        }
        Err(self.refused(f))
    }

    /// The message and status of a call the state tables do not allow.
    #[cold]
    #[inline(never)]
    fn refused(&mut self, f: Func) -> Status {
        if self.state == State::Fatal {
            self.log(
                Status::Fatal,
                &format!("{}: illegal call sequence: the instance is in state Fatal; only fmi3FreeInstance remains", f.name()),
            );
            return Status::Fatal;
        }
        let msg = if let Some(why) = f.not_provided() {
            format!("not provided: {why}")
        } else if let Some(kind) = f.only_for().filter(|&k| k != self.kind) {
            format!(
                "illegal call sequence: a {} function, and this instance was instantiated for {}",
                kind.name(),
                self.kind.name()
            )
        } else if f == Func::EnterConfigurationMode
            && matches!(self.state, State::EventMode | State::StepMode)
        {
            "illegal call sequence: Reconfiguration Mode must not be entered, the FMU has no tunable structural parameter (2.3); n_modes is fixed: set it in Configuration Mode, from Instantiated".into()
        } else if f == Func::EnterConfigurationMode && self.state == State::ContinuousTimeMode {
            "illegal call sequence: not allowed in Continuous-Time Mode (3.2.1, 2.3: in Model Exchange, Reconfiguration Mode is entered from Event Mode only), and Reconfiguration Mode must not be entered at all, the FMU has no tunable structural parameter (2.3); n_modes is fixed: set it in Configuration Mode, from Instantiated".into()
        } else if f == Func::EnterEventMode && self.kind == Kind::CoSimulation && !self.event_mode {
            "illegal call sequence: Event Mode of Co-Simulation needs eventModeUsed = true at fmi3InstantiateCoSimulation".into()
        } else {
            format!(
                "illegal call sequence: not allowed in {} (allowed in: {})",
                self.state.name(),
                f.allowed_states(self.kind, self.event_mode)
            )
        };
        self.fail(f, &msg)
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Status {
        let known = self.core.variant.log_categories;
        let mut flags = self.categories.clone();
        if categories.is_empty() {
            flags.iter_mut().for_each(|c| *c = on);
        }
        for name in categories {
            match known.iter().position(|c| c == name) {
                Some(i) => flags[i] = on,
                None => {
                    return self.fail(
                        Func::SetDebugLogging,
                        &format!(
                            "unknown log category \"{name}\" (the modelDescription declares {})",
                            known.join(", ")
                        ),
                    )
                }
            }
        }
        self.categories = flags;
        self.calls_on = self.category_on("logCalls");
        Status::Ok
    }

    pub fn enter_configuration_mode(&mut self) -> Status {
        self.n_pending = self.core.n;
        self.state = State::ConfigurationMode;
        Status::Ok
    }

    /// Resizes every array to the n_modes set: a new model of that many modes, with the scalar
    /// parameters and inputs set so far carried over and the arrays at the N-mode start values.
    pub fn exit_configuration_mode(&mut self) -> Status {
        let n = self.n_pending;
        if n != self.core.n {
            let mut core = Core::new(self.iface, n);
            for (k, v) in self.iface.variables.iter().enumerate() {
                let settable =
                    matches!(v.causality, Fmi3Causality::Parameter | Fmi3Causality::Input);
                if v.pattern.is_some() || !settable {
                    continue;
                }
                let vr = self.core.elements[k][0];
                let old = self.core.block.as_mut();
                let carried = match v.ty {
                    Fmi3Type::Float64 => old
                        .get_real(vr, &self.core.x)
                        .map(|x| core.block.set_real(vr, x)),
                    Fmi3Type::Int32 => old.get_integer(vr).map(|x| core.block.set_integer(vr, x)),
                    Fmi3Type::Boolean => old.get_boolean(vr).map(|x| core.block.set_boolean(vr, x)),
                    _ => None,
                };
                if let Some(Err(e)) = carried {
                    return self.fail(
                        Func::ExitConfigurationMode,
                        &format!(
                            "{} could not be carried over to n_modes = {n}: {e:?}",
                            v.name
                        ),
                    );
                }
            }
            core.block.start_states(&mut core.x);
            self.core = core;
        }
        self.state = State::Instantiated;
        Status::Ok
    }

    pub fn enter_initialization_mode(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Status {
        let f = Func::EnterInitializationMode;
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
        self.clock.tolerance = tolerance.unwrap_or(self.core.variant.default_tolerance);
        self.clock.start_time = start;
        self.clock.stop_time = stop;
        self.clock.time = start;
        self.clock.last_successful_time = start;
        self.state = State::InitializationMode;
        Status::Ok
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        match self.core.block.exit_initialization() {
            Ok(()) => {
                let core = &mut self.core;
                core.block.start_states(&mut core.x);
                self.clock.last_successful_time = self.clock.time;
                // 2.3: Model Exchange goes on in Event Mode; Co-Simulation in Step Mode, or in
                // Event Mode with eventModeUsed.
                self.state = match (self.kind, self.event_mode) {
                    (Kind::ModelExchange, _) | (Kind::CoSimulation, true) => State::EventMode,
                    (Kind::CoSimulation, false) => State::StepMode,
                };
                Status::Ok
            }
            Err(why) => self.fail(Func::ExitInitializationMode, &why),
        }
    }

    pub fn enter_event_mode(&mut self) -> Status {
        self.clock.last_successful_time = self.clock.time;
        self.state = State::EventMode;
        Status::Ok
    }

    pub fn terminate(&mut self) -> Status {
        self.state = State::Terminated;
        Status::Ok
    }

    /// 2.3: the same state as after instantiation, every variable at its default (n_modes too).
    pub fn reset(&mut self) -> Status {
        self.core = Core::new(self.iface, self.iface.n_modes_start);
        self.n_pending = self.core.n;
        self.clock = Clock::new(self.core.variant.default_tolerance);
        self.breached = Breaches::NONE;
        self.discarded = Breaches::NONE;
        self.state = State::Instantiated;
        self.finished_until = f64::NEG_INFINITY;
        Status::Ok
    }

    /// At an accepted point (a communication point, a completed integrator step): each soft
    /// rule the state has just entered is logged as a warning naming the rule (logStatusWarning)
    /// and the call goes on with fmi3OK, as in the FMI 2.0 layer; a rule that has been left is
    /// noted under logStatusWarning with status fmi3OK, and is reported again when it is entered
    /// again. Unlike the FMI 2.0 layer, nothing is logged with logging off: FMI 3.0 forbids
    /// logMessage then (2.3, fmi3Instantiate). The hard rules are the caller's.
    fn record_validity(&mut self, f: Func) {
        let (t, block) = (self.clock.time, self.core.block.as_mut());
        let now = block.breaches_inside_hard(t, &self.core.x);
        if now == self.breached {
            return;
        }
        let Some(change) =
            validity::change_to(block, t, &self.core.x, self.breached, now, f.name())
        else {
            return;
        };
        for message in &change.entered {
            self.log(Status::Warning, message);
        }
        if self.category_on("logStatusWarning") {
            for message in &change.left {
                (self.logger)(Status::Ok, "logStatusWarning", message);
            }
        }
        self.breached = change.now;
    }

    // The lookups run for every reference of every get and set; their messages are formatted
    // apart, in cold functions, so that the checks inline into the callers.
    #[inline(always)]
    fn variable(&mut self, f: Func, vr: u32) -> Result<(usize, &'static Fmi3Variable), Status> {
        match self.by_vr.get(&vr) {
            Some(&k) => Ok((k, &self.iface.variables[k])),
            None => Err(self.unknown_reference(f, vr)),
        }
    }

    #[cold]
    #[inline(never)]
    fn unknown_reference(&mut self, f: Func, vr: u32) -> Status {
        self.fail(
            f,
            &format!("unknown value reference {vr} (not in the modelDescription)"),
        )
    }

    /// The variable `vr` of the type the function reads or writes.
    #[inline(always)]
    fn typed(
        &mut self,
        f: Func,
        t: VType,
        vr: u32,
    ) -> Result<(usize, &'static Fmi3Variable), Status> {
        let (k, v) = self.variable(f, vr)?;
        if vtype_of(v.ty) != t {
            return Err(self.wrong_type(f, t, vr, v));
        }
        Ok((k, v))
    }

    #[cold]
    #[inline(never)]
    fn wrong_type(&mut self, f: Func, t: VType, vr: u32, v: &Fmi3Variable) -> Status {
        self.fail(
            f,
            &format!(
                "{} (value reference {vr}) is a {} variable, not {t:?}",
                v.name,
                v.ty.name()
            ),
        )
    }

    /// The slot of `vr`, if a variable has that reference.
    #[inline(always)]
    fn find_slot(&self, vr: u32) -> Option<&Slot> {
        match self.core.dense.get(vr as usize) {
            Some(slot) if slot.code != 0 => Some(slot),
            Some(_) => None,
            None => self.find_slot_sparse(vr),
        }
    }

    /// The slot of `vr`, one of no type if no variable has that reference.
    #[inline(always)]
    fn slot_or_none(&self, vr: u32) -> &Slot {
        match self.core.dense.get(vr as usize) {
            Some(slot) => slot,
            None => self.find_slot_sparse(vr).unwrap_or(&Slot::NONE),
        }
    }

    #[inline(never)]
    fn find_slot_sparse(&self, vr: u32) -> Option<&Slot> {
        self.by_vr.get(&vr).map(|&k| &self.core.slots[k])
    }

    /// Why `vr` names no variable of type `t`, reported.
    #[cold]
    #[inline(never)]
    fn bad_reference(&mut self, f: Func, t: VType, vr: u32) -> Status {
        match self.typed(f, t, vr) {
            Err(s) => s,
            Ok(_) => unreachable!("a slot's type is its variable's"),
        }
    }

    /// The slot of a reference `check_count` has accepted.
    #[inline(always)]
    fn checked_slot(&self, vr: u32) -> &Slot {
        self.find_slot(vr)
            .expect("a value reference checked before")
    }

    /// The number of values of variable k: its elements (n_modes for an array).
    fn size(&self, k: usize) -> usize {
        self.core.slots[k].len()
    }

    /// nValues against the values the references hold (2.2.6: arrays are serialized).
    #[inline(always)]
    fn check_count(
        &mut self,
        f: Func,
        t: VType,
        vrs: &[u32],
        n_values: usize,
    ) -> Result<(), Status> {
        let want = Slot::type_code(t);
        let mut total = 0;
        for &vr in vrs {
            let code = self.find_slot(vr).map_or(0, |slot| slot.code);
            if code & 0xff != want {
                return Err(self.bad_reference(f, t, vr));
            }
            total += (code >> 8) as usize;
        }
        if total != n_values {
            return Err(self.wrong_count(f, vrs.len(), total, n_values));
        }
        Ok(())
    }

    #[cold]
    #[inline(never)]
    fn wrong_count(&mut self, f: Func, n_vrs: usize, total: usize, n_values: usize) -> Status {
        self.fail(
            f,
            &format!("nValues = {n_values}, the {n_vrs} value references hold {total} values (arrays count every element)"),
        )
    }

    /// Whether variable `v` may be set in the present state (the tables of 2.3).
    fn may_set(&self, v: &Fmi3Variable) -> Result<(), String> {
        use Fmi3Causality as C;
        let structural = v.causality == C::StructuralParameter;
        let calculated = matches!(
            v.causality,
            C::Output | C::Local | C::CalculatedParameter | C::Independent
        );
        if calculated {
            let what = match v.causality {
                C::Independent => "is the independent variable",
                _ => "is calculated by the FMU",
            };
            return Err(format!("{} {what} and can never be set", v.name));
        }
        if settable_in(v, self.state) {
            return Ok(());
        }
        let state = self.state.name();
        Err(match (structural, v.variability) {
            (true, _) => format!("{} is a structural parameter: settable only in Configuration Mode (2.3), this is {state}", v.name),
            (false, _) if self.state == State::ConfigurationMode => format!("{} is not a structural parameter: Configuration Mode sets only those (2.3)", v.name),
            (false, Variability::Fixed) => format!("{} is a fixed parameter: settable only in Instantiated and Initialization Mode (2.3), this is {state}", v.name),
            (false, Variability::Tunable) => format!("{} is a tunable parameter: not settable in {state} (2.3: Instantiated, Initialization, Event and Step Mode)", v.name),
            _ => format!("{} cannot be set in {state} (2.3: Continuous-Time Mode sets continuous inputs only)", v.name),
        })
    }

    fn rejected(&mut self, f: Func, name: &str, r: Rejection) -> Status {
        match r {
            Rejection::Discard(msg) => {
                self.log(Status::Discard, &format!("{}: {name}: {msg}", f.name()));
                Status::Discard
            }
            Rejection::Error(msg) => self.fail(f, &msg),
        }
    }

    /// fmi3GetFloat64: time from the clock, states from x, derivatives evaluated at x, the rest
    /// from the model at x.
    // Inlined into the boundary's function: the call an importer makes every step.
    #[inline(always)]
    pub fn get_float64(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        if self.get_float64_fast(vrs, out) {
            return Status::Ok;
        }
        self.get_float64_checked(vrs, out)
    }

    /// The call an importer makes every step, in one pass: true if every reference is a
    /// Float64 variable with a value in this state, nValues is their count, and every value is
    /// a state or the model's, and finite. Only `out` is written; any other call is
    /// answered by `get_float64_checked` from the start, with its checks and messages in their
    /// order (the model's getters are pure: read twice, a value is the same).
    #[inline(always)]
    fn get_float64_fast(&mut self, vrs: &[u32], out: &mut [f64]) -> bool {
        let bit = state_bit(self.state);
        let mut rest = out;
        for &vr in vrs {
            let slot = *self.slot_or_none(vr);
            let core = &mut self.core;
            let len = slot.len();
            if !Slot::admits(slot.readable, VType::Float64, bit) || rest.len() < len {
                return false;
            }
            let (dst, tail) = std::mem::take(&mut rest).split_at_mut(len);
            rest = tail;
            if slot.states != Slot::NO_STATES {
                let j = slot.states as usize;
                let Some(run) = core.x.get(j..j + len) else {
                    return false;
                };
                // A value that is not finite ends the pass (the checked path reports it); the
                // exit also keeps the loop a loop, cheaper than the call of memcpy it would be,
                // and a scalar is read without one.
                if let ([o], [v]) = (&mut *dst, run) {
                    if !v.is_finite() {
                        return false;
                    }
                    *o = *v;
                    continue;
                }
                for (o, &v) in dst.iter_mut().zip(run) {
                    if !v.is_finite() {
                        return false;
                    }
                    *o = v;
                }
            } else if slot.blocks {
                let start = slot.start as usize;
                for (o, &evr) in dst.iter_mut().zip(&core.flat_vrs[start..start + len]) {
                    match core.block.get_real(evr, &core.x) {
                        Some(v) if v.is_finite() => *o = v,
                        _ => return false,
                    }
                }
            } else {
                // Time, n_modes, the derivatives (f evaluated once per call) and runs of
                // mixed roles are left to the checked path.
                return false;
            }
        }
        rest.is_empty()
    }

    /// fmi3GetFloat64 with every check in the standard's order and every message.
    #[inline(never)]
    fn get_float64_checked(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        let f = Func::Get(VType::Float64);
        if let Err(s) = self.check_count(f, VType::Float64, vrs, out.len()) {
            return s;
        }
        let bit = state_bit(self.state);
        let mut status = Status::Ok;
        let mut evaluated = false;
        let mut i = 0;
        for &vr in vrs {
            let slot = *self.checked_slot(vr);
            let (k, len) = (slot.k as usize, slot.len());
            if slot.readable as u8 & bit == 0 {
                return self.no_value_yet(f, k);
            }
            if slot.states != Slot::NO_STATES {
                let j = slot.states as usize;
                let mut finite = true;
                // Element by element: the runs are one value or n_modes, shorter than a
                // call of memcpy is worth.
                for e in 0..len {
                    let v = self.core.x[j + e];
                    out[i + e] = v;
                    finite &= v.is_finite();
                }
                if !finite {
                    status = status.max(self.out_of_range_run(f, k, &out[i..i + len]));
                }
                i += len;
                continue;
            }
            let start = slot.start as usize;
            for e in 0..len {
                let (evr, role) = (
                    self.core.flat_vrs[start + e],
                    self.core.flat_roles[start + e],
                );
                let value = match role {
                    Role::Independent => Some(self.clock.time),
                    Role::State(j) => Some(self.core.x[j]),
                    Role::Derivative(j) if evaluated => Some(self.core.dx[j]),
                    Role::Derivative(j) => match self.evaluate_derivatives(f) {
                        Ok(()) => {
                            evaluated = true;
                            Some(self.core.dx[j])
                        }
                        Err(s) => return s,
                    },
                    Role::Structural => Some(self.core.n as f64),
                    Role::Block => self.core.block.get_real(evr, &self.core.x),
                };
                match value {
                    Some(v) if v.is_finite() => out[i] = v,
                    Some(v) => {
                        out[i] = v;
                        status = status.max(self.out_of_range(f, k, e, v));
                    }
                    None => return self.unavailable(f, k, evr),
                }
                i += 1;
            }
        }
        status
    }

    /// `out_of_range` for each value of a run of states that is not finite.
    #[cold]
    #[inline(never)]
    fn out_of_range_run(&mut self, f: Func, k: usize, values: &[f64]) -> Status {
        let mut status = Status::Ok;
        for (e, &v) in values.iter().enumerate() {
            if !v.is_finite() {
                status = status.max(self.out_of_range(f, k, e, v));
            }
        }
        status
    }

    #[cold]
    #[inline(never)]
    fn out_of_range(&mut self, f: Func, k: usize, e: usize, v: f64) -> Status {
        let name = self.iface.variables[k].name;
        let t = self.clock.time;
        self.log(Status::Discard, &format!("{}: {name}[{}] = {v} at t = {t}: the state is outside the range the equations can be evaluated in", f.name(), e + 1));
        Status::Discard
    }

    #[cold]
    #[inline(never)]
    fn no_value_yet(&mut self, f: Func, k: usize) -> Status {
        let why = format!(
            "{} is calculated and has no value in {} (2.3: only start values before Initialization Mode)",
            self.iface.variables[k].name,
            self.state.name()
        );
        self.fail(f, &why)
    }

    fn unavailable(&mut self, f: Func, k: usize, evr: u32) -> Status {
        let name = self.iface.variables[k].name;
        let why = match self.core.block.prepare() {
            Err(why) => why,
            Ok(()) => match self.core.block.why_unavailable(evr) {
                Some(why) => {
                    self.log(
                        Status::Discard,
                        &format!("{}: {name} is not available: {why}", f.name()),
                    );
                    return Status::Discard;
                }
                None => format!("no value in {}", self.state.name()),
            },
        };
        self.fail(f, &format!("{name} is not available: {why}"))
    }

    fn evaluate_derivatives(&mut self, f: Func) -> Result<(), Status> {
        if let Err(why) = self.core.block.prepare() {
            return Err(self.fail(f, &format!("the equations cannot be evaluated: {why}")));
        }
        let core = &mut self.core;
        core.block.derivatives(&core.x, &mut core.dx);
        Ok(())
    }

    /// fmi3SetFloat64/Int32/Boolean: every reference, count and value checked before any is
    /// set, so a call that breaks a rule sets nothing; a discarded value leaves the others set.
    fn set_values<T: Copy>(
        &mut self,
        t: VType,
        vrs: &[u32],
        values: &[T],
        check: impl Fn(&dyn Block, u32, T) -> Result<(), Rejection>,
        set: impl Fn(&mut dyn Block, u32, T) -> Result<(), Rejection>,
    ) -> Status {
        if self.set_accepted(t, vrs, values, &check) {
            return self.set_checked(Func::Set(t), vrs, values, set);
        }
        let f = Func::Set(t);
        if let Err(s) = self.check_count(f, t, vrs, values.len()) {
            return s;
        }
        let bit = state_bit(self.state);
        for &vr in vrs {
            let slot = self.checked_slot(vr);
            if slot.settable as u8 & bit == 0 {
                let k = slot.k as usize;
                return self.not_settable(f, k);
            }
        }
        let mut i = 0;
        for &vr in vrs {
            let slot = self.checked_slot(vr);
            let (start, len) = (slot.start as usize, slot.len());
            for &evr in &self.core.flat_vrs[start..start + len] {
                if let Err(Rejection::Error(msg)) = check(self.core.block.as_ref(), evr, values[i])
                {
                    return self.fail(f, &msg);
                }
                i += 1;
            }
        }
        self.set_checked(f, vrs, values, set)
    }

    /// The checks of `set_values` in one pass, for the call an importer makes every step: true
    /// if every reference is a variable of type `t` settable in this state, nValues is their
    /// count, and the model accepts every value. Nothing is set or reported; on false the
    /// checks run again one by one, with their messages in their order.
    #[inline(always)]
    fn set_accepted<T: Copy>(
        &self,
        t: VType,
        vrs: &[u32],
        values: &[T],
        check: &impl Fn(&dyn Block, u32, T) -> Result<(), Rejection>,
    ) -> bool {
        let bit = state_bit(self.state);
        let mut rest = values;
        for &vr in vrs {
            let slot = self.slot_or_none(vr);
            let len = slot.len();
            if !Slot::admits(slot.settable, t, bit) || rest.len() < len {
                return false;
            }
            let (these, tail) = rest.split_at(len);
            rest = tail;
            let start = slot.start as usize;
            for (&value, &evr) in these.iter().zip(&self.core.flat_vrs[start..start + len]) {
                if check(self.core.block.as_ref(), evr, value).is_err() {
                    return false;
                }
            }
        }
        rest.is_empty()
    }

    /// The Float64 call an importer makes every step (its inputs), set the way the FMI 2.0 layer
    /// sets it: true if every reference is a Float64 variable settable in this state, nValues
    /// is their count, and the model took the values whole as finite inputs
    /// (`Block::set_finite_inputs`, which sets all or none). The model's references of the
    /// values are the call's own when every reference is a scalar, or the run of the one array
    /// referenced; any other call sets nothing here and is left to `set_values`, with its checks
    /// and messages in their order.
    #[inline(always)]
    fn set_finite_inputs(&mut self, vrs: &[u32], values: &[f64]) -> bool {
        let bit = state_bit(self.state);
        let (mut total, mut own) = (0, true);
        let mut run = 0..0;
        for &vr in vrs {
            let slot = self.slot_or_none(vr);
            if !Slot::admits(slot.settable, VType::Float64, bit) {
                return false;
            }
            let (start, len) = (slot.start as usize, slot.len());
            total += len;
            own &= slot.own;
            run = start..start + len;
        }
        let elements = match vrs.len() {
            _ if own => vrs,
            1 => &self.core.flat_vrs[run],
            _ => return false,
        };
        total == values.len() && self.core.block.set_finite_inputs(elements, values)
    }

    /// The values of a call whose references, count and values are checked, set in order; a
    /// discarded value leaves the others set.
    #[inline(always)]
    fn set_checked<T: Copy>(
        &mut self,
        f: Func,
        vrs: &[u32],
        values: &[T],
        set: impl Fn(&mut dyn Block, u32, T) -> Result<(), Rejection>,
    ) -> Status {
        let mut worst = Status::Ok;
        let mut i = 0;
        for &vr in vrs {
            let slot = *self.checked_slot(vr);
            let (k, start, len) = (slot.k as usize, slot.start as usize, slot.len());
            for e in start..start + len {
                let evr = self.core.flat_vrs[e];
                if let Err(r) = set(self.core.block.as_mut(), evr, values[i]) {
                    let s = self.rejected(f, self.iface.variables[k].name, r);
                    if s >= Status::Error {
                        return s;
                    }
                    worst = worst.max(s);
                }
                i += 1;
            }
        }
        self.follow_start_values();
        worst
    }

    /// Until initialization ends, the states are the ones the parameters and inputs start from.
    #[inline]
    fn follow_start_values(&mut self) {
        if matches!(self.state, State::Instantiated | State::InitializationMode) {
            let core = &mut self.core;
            core.block.start_states(&mut core.x);
        }
    }

    /// Why variable k may not be set in this state, reported.
    #[cold]
    #[inline(never)]
    fn not_settable(&mut self, f: Func, k: usize) -> Status {
        let why = match self.may_set(&self.iface.variables[k]) {
            Err(why) => why,
            Ok(()) => unreachable!("the settable mask is may_set's rule"),
        };
        self.fail(f, &why)
    }

    #[inline(always)]
    pub fn set_float64(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        if self.set_finite_inputs(vrs, values) {
            self.follow_start_values();
            return Status::Ok;
        }
        self.set_values(
            VType::Float64,
            vrs,
            values,
            |m, vr, x| m.check_real(vr, x),
            |m, vr, x| m.set_real(vr, x),
        )
    }

    pub fn set_int32(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        self.set_values(
            VType::Int32,
            vrs,
            values,
            |m, vr, x| m.check_integer(vr, x),
            |m, vr, x| m.set_integer(vr, x),
        )
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Status {
        self.set_values(
            VType::Boolean,
            vrs,
            values,
            |_, _, _| Ok(()),
            |m, vr, x| m.set_boolean(vr, x),
        )
    }

    pub fn get_int32(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        let f = Func::Get(VType::Int32);
        if let Err(s) = self.check_count(f, VType::Int32, vrs, out.len()) {
            return s;
        }
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let k = self.by_vr[&vr];
            let evr = self.core.elements[k][0];
            match self.core.block.get_integer(evr) {
                Some(v) => *slot = v,
                None => return self.unavailable(f, k, evr),
            }
        }
        Status::Ok
    }

    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Status {
        let f = Func::Get(VType::Boolean);
        if let Err(s) = self.check_count(f, VType::Boolean, vrs, out.len()) {
            return s;
        }
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let k = self.by_vr[&vr];
            let evr = self.core.elements[k][0];
            match self.core.block.get_boolean(evr) {
                Some(v) => *slot = v,
                None => return self.unavailable(f, k, evr),
            }
        }
        Status::Ok
    }

    /// fmi3GetUInt64: n_modes, the one UInt64 (in Configuration Mode, the value set there).
    pub fn get_uint64(&mut self, vrs: &[u32], out: &mut [u64]) -> Status {
        let f = Func::Get(VType::UInt64);
        if let Err(s) = self.check_count(f, VType::UInt64, vrs, out.len()) {
            return s;
        }
        let n = match self.state {
            State::ConfigurationMode => self.n_pending,
            _ => self.core.n,
        };
        out.iter_mut().for_each(|v| *v = n as u64);
        Status::Ok
    }

    /// fmi3SetUInt64: n_modes, in Configuration Mode, within its range.
    pub fn set_uint64(&mut self, vrs: &[u32], values: &[u64]) -> Status {
        let f = Func::Set(VType::UInt64);
        if let Err(s) = self.check_count(f, VType::UInt64, vrs, values.len()) {
            return s;
        }
        for &vr in vrs {
            let k = self.by_vr[&vr];
            if let Err(why) = self.may_set(&self.iface.variables[k]) {
                return self.fail(f, &why);
            }
        }
        let (lo, hi) = self.iface.n_modes_range;
        if let Some(&bad) = values.iter().find(|&&v| v < lo as u64 || v > hi as u64) {
            return self.fail(
                f,
                &format!("n_modes = {bad} is outside its range {lo}..{hi} (min and max of the modelDescription)"),
            );
        }
        if let Some(&n) = values.last() {
            self.n_pending = n as usize;
        }
        Status::Ok
    }

    /// The types no variable has: references are still checked, and only an empty call is OK.
    /// A get or set of a type no variable has: the references and nValues are checked as for
    /// the types the FMUs use, so that fmi3OK (no reference, nValues = 0) has nothing to move.
    pub fn check_untyped(&mut self, f: Func, t: VType, vrs: &[u32], n_values: usize) -> Status {
        match self.check_count(f, t, vrs, n_values) {
            Ok(()) => Status::Ok,
            Err(s) => s,
        }
    }

    pub fn unsupported(&mut self, f: Func, why: &str) -> Status {
        self.fail(f, &format!("not supported: {why}"))
    }
}

#[cfg(test)]
mod tests {
    use super::VrTable;
    use std::collections::HashMap;

    #[test]
    fn the_value_reference_table_finds_what_a_map_finds() {
        for iface in crate::fmi3::interface::ALL {
            let vrs: Vec<u32> = iface.variables.iter().map(|v| v.vr).collect();
            let table = VrTable::new(vrs.iter().copied());
            let map: HashMap<u32, usize> = vrs.iter().enumerate().map(|(k, &r)| (r, k)).collect();
            assert!(
                table.sparse.is_empty(),
                "{}: a reference above the dense table",
                iface.model_identifier
            );
            for vr in 0..=*vrs.iter().max().unwrap() + 2 {
                assert_eq!(table.get(&vr), map.get(&vr), "value reference {vr}");
            }
            assert_eq!(table.get(&u32::MAX), None);
        }
        // References beyond the dense part, a repeated one, and the gaps between them.
        let vrs = [3, 70_000, 5, 1 << 31, 70_000, u32::MAX];
        let table = VrTable::new(vrs.iter().copied());
        let map: HashMap<u32, usize> = vrs.iter().enumerate().map(|(k, &r)| (r, k)).collect();
        for vr in [
            0,
            3,
            4,
            5,
            6,
            69_999,
            70_000,
            70_001,
            1 << 31,
            u32::MAX - 1,
            u32::MAX,
        ] {
            assert_eq!(table.get(&vr), map.get(&vr), "value reference {vr}");
        }
    }
}
