//! One FMU instance, safe: the clock, the state machine, argument and access checks, logging
//! and FMU states. The C boundary (`fmi2::exports`) only turns pointers into slices and calls in.

use super::state::{Func, State};
use crate::integrator::Tolerance;
use crate::interface::{BaseType, Causality, Initial, Interface, Variability, Variable};
use crate::model::{Model, Rejection};
use crate::snapshot::{checksum, ReadError, Reader, Writer};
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

/// How far `currentCommunicationPoint` may differ from the FMU's time, relative to
/// max(1, |time|): room for a master that sums its steps while the FMU assigns tc + h.
pub const TIME_MATCH_TOLERANCE: f64 = 1e-9;

/// Everything an FMU state holds: the model and the layer's own part.
struct Snapshot {
    model: Box<dyn Model>,
    clock: Clock,
    state: State,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Clock {
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    tolerance: f64,
    experiment_set: bool,
    last_successful_time: f64,
}

impl Clock {
    fn new(interface: &Interface) -> Self {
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

/// The lookup table behind `Instance::variable`; value references are small (under 256 here).
fn index_by_reference(interface: &'static Interface) -> Vec<[Option<&'static Variable>; 4]> {
    let top = interface
        .variables
        .iter()
        .map(|v| v.vr as usize + 1)
        .max()
        .unwrap_or(0);
    let mut table = vec![[None; 4]; top];
    for v in interface.variables {
        table[v.vr as usize][v.ty.base() as usize] = Some(v);
    }
    table
}

const STATE_MAGIC: &[u8; 4] = b"FXAS";
const STATE_FORMAT: u32 = 1;

pub struct Instance {
    pub name: String,
    interface: &'static Interface,
    create: fn() -> Box<dyn Model>,
    model: Box<dyn Model>,
    clock: Clock,
    pub state: State,
    logger: Logger,
    categories: Vec<bool>,
    /// Whether logCalls is on, kept beside `categories` so the per-call check is one load.
    calls_on: bool,
    /// The variables by value reference and base type: fmi2Get/SetXXX look each one up.
    by_vr: Vec<[Option<&'static Variable>; 4]>,
    /// FMU states by handle; a handle is the address of its boxed snapshot, so no two live
    /// states of any instances in the process share one.
    snapshots: HashMap<usize, Box<Snapshot>>,
    /// Test builds only: make the next call panic (see `exports::flexarm_test_panic_on_next_call`).
    #[cfg(feature = "test-hooks")]
    pub panic_on_next_call: bool,
}

impl Instance {
    pub fn new(
        name: &str,
        interface: &'static Interface,
        create: fn() -> Box<dyn Model>,
        logger: Logger,
        logging_on: bool,
    ) -> Self {
        Instance {
            name: name.to_owned(),
            interface,
            create,
            model: create(),
            clock: Clock::new(interface),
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
        self.log(Status::Error, &format!("{}: {message}", f.name()));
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
        if f.allowed_in(self.state) {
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
        match self.model.exit_initialization() {
            Ok(()) => {
                self.state = State::StepComplete;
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
        self.model = (self.create)();
        self.clock = Clock::new(self.interface);
        self.state = State::Instantiated;
        Status::Ok
    }

    /// The numbered cells of the table in 4.2.4, for one variable.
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
            State::StepComplete => {
                v.causality == Causality::Input
                    || (v.causality == Causality::Parameter
                        && v.variability == Variability::Tunable)
            }
            _ => false,
        }
    }

    fn variable(&mut self, f: Func, base: BaseType, vr: u32) -> Result<&'static Variable, Status> {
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
    fn check_get(&mut self, f: Func, base: BaseType, vr: u32) -> Result<&'static Variable, Status> {
        self.variable(f, base, vr)
    }

    fn check_set(&mut self, f: Func, base: BaseType, vr: u32) -> Result<&'static Variable, Status> {
        let v = self.variable(f, base, vr)?;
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

    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        let time = self.clock.time;
        self.get_values(
            Func::GetReal,
            BaseType::Real,
            vrs,
            out,
            Some(time),
            |m, vr| m.get_real(vr),
        )
    }

    /// fmi2GetReal/Integer: each reference checked, then read from the model (the independent
    /// variable, time, from the layer's own clock).
    fn get_values<T: Copy>(
        &mut self,
        f: Func,
        base: BaseType,
        vrs: &[u32],
        out: &mut [T],
        independent: Option<T>,
        get: fn(&mut dyn Model, u32) -> Option<T>,
    ) -> Status {
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let v = match self.check_get(f, base, vr) {
                Ok(v) => v,
                Err(s) => return s,
            };
            let value = match (v.causality, independent) {
                (Causality::Independent, Some(t)) => Some(t),
                _ => get(self.model.as_mut(), vr),
            };
            match value {
                Some(x) => *slot = x,
                None => {
                    let state = self.state.name();
                    return self.fail(f, &format!("{} is not available in state {state}", v.name));
                }
            }
        }
        Status::Ok
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        self.set_values(
            Func::SetReal,
            BaseType::Real,
            vrs,
            values,
            |m, vr, x| m.check_real(vr, x),
            |m, vr, x| m.set_real(vr, x),
        )
    }

    /// fmi2SetReal/Integer: every reference and value is checked before any is set, so a call
    /// that breaks a rule sets nothing; a value the model discards leaves the others set.
    fn set_values<T: Copy>(
        &mut self,
        f: Func,
        base: BaseType,
        vrs: &[u32],
        values: &[T],
        check: fn(&dyn Model, u32, T) -> Result<(), Rejection>,
        set: fn(&mut dyn Model, u32, T) -> Result<(), Rejection>,
    ) -> Status {
        for &vr in vrs {
            if let Err(s) = self.check_set(f, base, vr) {
                return s;
            }
        }
        for (&vr, &x) in vrs.iter().zip(values) {
            if let Err(Rejection::Error(msg)) = check(self.model.as_ref(), vr, x) {
                return self.fail(f, &msg);
            }
        }
        let mut worst = Status::Ok;
        for (&vr, &x) in vrs.iter().zip(values) {
            if let Err(r) = set(self.model.as_mut(), vr, x) {
                let v = self.interface.find(base, vr).expect("checked above");
                let s = self.rejected(f, v, r);
                if s >= Status::Error {
                    return s;
                }
                worst = worst.max(s);
            }
        }
        worst
    }

    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        self.get_values(
            Func::GetInteger,
            BaseType::Integer,
            vrs,
            out,
            None,
            |m, vr| m.get_integer(vr),
        )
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

    /// Boolean and String variables: the models have none, but references are still checked.
    pub fn check_untyped(&mut self, f: Func, base: BaseType, vrs: &[u32]) -> Status {
        for &vr in vrs {
            let checked = match f {
                Func::GetBoolean | Func::GetString => self.check_get(f, base, vr),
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

    pub fn do_step(&mut self, tc: f64, h: f64) -> Status {
        let f = Func::DoStep;
        let time = self.clock.time;
        if !(h.is_finite() && h > 0.0) {
            return self.fail(
                f,
                &format!("communicationStepSize = {h} must be finite and > 0"),
            );
        }
        if !tc.is_finite() || (tc - time).abs() > TIME_MATCH_TOLERANCE * time.abs().max(1.0) {
            return self.fail(
                f,
                &format!("currentCommunicationPoint = {tc} is not the FMU's time {time} (4.2.2: tc must match the state)"),
            );
        }
        let end = tc + h;
        // Found by the fuzzer: tc = h = f64::MAX made the end time infinite.
        if !(end.is_finite() && end > tc) {
            return self.fail(
                f,
                &format!("the step from tc = {tc} by h = {h} does not end at a finite later time"),
            );
        }
        if let Some(stop) = self.clock.stop_time {
            if end > stop + TIME_MATCH_TOLERANCE * stop.abs().max(1.0) {
                return self.fail(
                    f,
                    &format!("the step to {end} passes stopTime = {stop} (2.1.6: an error)"),
                );
            }
        }
        let tolerance = Tolerance::from_rtol(self.clock.tolerance);
        match self.model.do_step(tc, h, tolerance) {
            Ok(()) => {
                // Assigned, not accumulated: the master's tc is the time.
                self.clock.time = end;
                self.clock.last_successful_time = end;
                Status::Ok
            }
            Err(stopped) => {
                self.clock.time = stopped.reached;
                self.clock.last_successful_time = stopped.reached;
                self.state = State::StepFailed;
                self.log(
                    Status::Discard,
                    &format!(
                        "fmi2DoStep: stopped at t = {}: {}",
                        stopped.reached, stopped.why
                    ),
                );
                Status::Discard
            }
        }
    }

    pub fn last_successful_time(&self) -> f64 {
        self.clock.last_successful_time
    }

    fn snapshot(&self) -> Snapshot {
        Snapshot {
            model: self.model.clone_box(),
            clock: self.clock,
            state: self.state,
        }
    }

    /// Stores a snapshot: in the slot of `existing` (fmi2GetFMUstate and fmi2DeSerializeFMUstate
    /// with a non-NULL state reuse it, 2.1.8), else under a new handle.
    fn store(&mut self, f: Func, existing: Option<usize>, snap: Snapshot) -> Result<usize, Status> {
        match existing {
            Some(h) => match self.snapshots.get_mut(&h) {
                Some(slot) => {
                    **slot = snap;
                    Ok(h)
                }
                None => Err(self.fail(
                    f,
                    &format!("FMUstate {h:#x} was not made by this instance or was freed"),
                )),
            },
            None => {
                let boxed = Box::new(snap);
                let h = &*boxed as *const Snapshot as usize;
                self.snapshots.insert(h, boxed);
                Ok(h)
            }
        }
    }

    /// fmi2GetFMUstate: a new handle, or `existing` overwritten.
    pub fn get_fmu_state(&mut self, existing: Option<usize>) -> Result<usize, Status> {
        let snap = self.snapshot();
        self.store(Func::GetFMUstate, existing, snap)
    }

    pub fn set_fmu_state(&mut self, handle: usize) -> Status {
        match self.snapshots.get(&handle) {
            Some(s) => {
                self.model = s.model.clone_box();
                self.clock = s.clock;
                self.state = s.state;
                Status::Ok
            }
            None => self.fail(
                Func::SetFMUstate,
                &format!("FMUstate {handle:#x} was not made by this instance or was freed"),
            ),
        }
    }

    pub fn free_fmu_state(&mut self, handle: usize) -> Status {
        if self.snapshots.remove(&handle).is_some() {
            Status::Ok
        } else {
            self.fail(
                Func::FreeFMUstate,
                &format!("FMUstate {handle:#x} was not made by this instance or was freed"),
            )
        }
    }

    fn serialize(&self, s: &Snapshot) -> Vec<u8> {
        let mut w = Writer::default();
        w.bytes.extend_from_slice(STATE_MAGIC);
        w.u32(STATE_FORMAT);
        w.str(self.interface.guid);
        w.u8(s.state.to_tag());
        let c = &s.clock;
        for v in [
            c.time,
            c.start_time,
            c.stop_time.unwrap_or(f64::NAN),
            c.tolerance,
            c.last_successful_time,
        ] {
            w.f64(v);
        }
        w.u8(c.stop_time.is_some() as u8);
        w.u8(c.experiment_set as u8);
        s.model.save(&mut w);
        let sum = checksum(&w.bytes);
        w.u64(sum);
        w.bytes
    }

    pub fn serialized_bytes(&mut self, f: Func, handle: usize) -> Result<Vec<u8>, Status> {
        match self.snapshots.get(&handle) {
            Some(s) => Ok(self.serialize(s)),
            None => Err(self.fail(
                f,
                &format!("FMUstate {handle:#x} was not made by this instance or was freed"),
            )),
        }
    }

    fn deserialize(&self, bytes: &[u8]) -> Result<Snapshot, ReadError> {
        if bytes.len() < STATE_MAGIC.len() + 8 || &bytes[..4] != STATE_MAGIC {
            return Err(ReadError("not a flexarm-fmu state (bad magic)".into()));
        }
        let (body, sum) = bytes.split_at(bytes.len() - 8);
        if checksum(body) != u64::from_le_bytes(sum.try_into().unwrap()) {
            return Err(ReadError(
                "checksum mismatch: the bytes are corrupted or truncated".into(),
            ));
        }
        let mut r = Reader::new(&body[4..]);
        let format = r.u32()?;
        if format != STATE_FORMAT {
            return Err(ReadError(format!(
                "state format {format}, this FMU reads {STATE_FORMAT}"
            )));
        }
        let guid = r.str()?;
        if guid != self.interface.guid {
            return Err(ReadError(format!(
                "the state is of the FMU {guid}, this is {}",
                self.interface.guid
            )));
        }
        let state =
            State::from_tag(r.u8()?).ok_or_else(|| ReadError("unknown machine state".into()))?;
        let mut clock = Clock::new(self.interface);
        clock.time = r.f64()?;
        clock.start_time = r.f64()?;
        let stop = r.f64()?;
        clock.tolerance = r.f64()?;
        clock.last_successful_time = r.f64()?;
        clock.stop_time = (r.u8()? == 1).then_some(stop);
        clock.experiment_set = r.u8()? == 1;
        let mut model = (self.create)();
        model.load(&mut r)?;
        if r.remaining() != 0 {
            return Err(ReadError(format!(
                "{} bytes left over after the state",
                r.remaining()
            )));
        }
        // The checksum only catches accidents: the contents must also make sense together.
        let stepping = matches!(
            state,
            State::StepComplete | State::StepFailed | State::Terminated
        );
        if state == State::Fatal || stepping != model.is_initialized() {
            return Err(ReadError(format!(
                "machine state {} does not fit the model's state",
                state.name()
            )));
        }
        let times = [clock.time, clock.start_time, clock.last_successful_time];
        let tolerance_ok = clock.tolerance > 0.0 && clock.tolerance < 1.0;
        if !(times.iter().all(|t| t.is_finite()) && tolerance_ok) {
            return Err(ReadError(
                "the state's time or tolerance is not valid".into(),
            ));
        }
        Ok(Snapshot {
            model,
            clock,
            state,
        })
    }

    pub fn deserialize_fmu_state(
        &mut self,
        bytes: &[u8],
        existing: Option<usize>,
    ) -> Result<usize, Status> {
        match self.deserialize(bytes) {
            Ok(snap) => self.store(Func::DeSerializeFMUstate, existing, snap),
            Err(e) => Err(self.fail(Func::DeSerializeFMUstate, &e.0)),
        }
    }

    pub fn unsupported(&mut self, f: Func, why: &str) -> Status {
        self.fail(f, &format!("not supported: {why}"))
    }
}
