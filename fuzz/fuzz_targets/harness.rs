//! The fuzz harness, shared by the libFuzzer target (fuzz/fuzz_targets/fmi2_calls.rs) and the
//! stable replay test (tests/fuzz_replay.rs, which includes this file with `#[path]`).
//!
//! `run(data)` decodes the bytes into a sequence of FMI 2.0 calls on up to three instances of
//! the FMUs, Model Exchange and Co-Simulation, and makes them through the exported C functions
//! (by the safe wrappers of the test kit, `flexarm_fmu::test_kit::fmi2`), in-process, the way an importer would. Every
//! pointer passed keeps the C contract (arrays are at least `n` long or NULL, components are
//! live ones or NULL); everything else — call order, interface (ME calls on CS instances and the
//! reverse), value references, values, times, vector lengths nx, directional-derivative seeds,
//! state handles (including freed and foreign ones), serialized bytes — is the fuzzer's.
//!
//! It asserts (a failed assertion is a finding, reported as a panic / crash):
//! - every returned status is in 0..=4 and none is fmi2Fatal (the only sanctioned fmi2Fatal is
//!   the FMU's test-only panic hook, which this harness never triggers);
//! - no panic escapes an exported function (under libFuzzer the panic hook aborts even on a
//!   panic the FMU would catch, so a caught panic is a finding too);
//! - every Real read after fmi2OK is finite (fmi2GetReal, fmi2GetRealStatus,
//!   fmi2GetRealOutputDerivatives, fmi2GetContinuousStates, fmi2GetNominalsOfContinuousStates
//!   (also > 0), fmi2GetDerivatives, and fmi2GetDirectionalDerivative for finite seeds);
//! - a vector length nx (ni) other than the model's, or a NULL vector, is fmi2Error, never a
//!   crash; fmi2SetContinuousStates with a non-finite value is not fmi2OK, and after fmi2OK
//!   fmi2GetContinuousStates gives back what was set; fmi2SetTime with a non-finite time is not
//!   fmi2OK; the fmi2Boolean outputs of fmi2NewDiscreteStates / fmi2CompletedIntegratorStep are
//!   0 or 1;
//! - fmi2Instantiate returns NULL exactly for the refused argument combinations;
//! - the logger (the library's `Recorder`) always gets the instance's componentEnvironment,
//!   non-NULL strings, a status in 0..=4 and a format with no directive but "%%" (its
//!   `violations()` and `Recorder::stray_calls()` stay empty / zero).
//!
//! Work per input is bounded (MAX_OPS operations, MAX_BIG_STEPS expensive fmi2DoStep calls) so
//! that an input's run time stays well below libFuzzer's timeout.
//!
//! Encoding: each operation is an op byte (% OPS, see `World::one`), a slot byte (% MAX_INSTANCES),
//! then the op's own bytes; fuzz/seeds/make_seeds.py writes hand-made seeds in it.

#![allow(
    dead_code,
    clippy::missing_safety_doc,
    clippy::manual_is_multiple_of,
    clippy::manual_range_patterns
)]

use flexarm_fmu::interface::{
    arm_controller, flexible_arm, BaseType, Causality, Interface, ARM_CONTROLLER_MODES,
    FLEXIBLE_ARM_MODES,
};
use flexarm_fmu::test_kit::fmi2::*;
use libc::{c_char, c_int, c_void};
use std::ffi::CString;
use std::ptr::{null, null_mut};

pub const MAX_OPS: usize = 160;
/// fmi2DoStep calls allowed per input whose step may take many internal integrator steps
/// (h > 0.5 s, or a tolerance below 1e-9). The integrator caps one call at 10^6 steps.
pub const MAX_BIG_STEPS: usize = 2;
pub const MAX_INSTANCES: usize = 3;
/// Number of operations the op byte selects from.
pub const OPS: u8 = 50;
/// Vector lengths the harness passes at most (arrays are allocated that long).
const MAX_VECTOR: usize = 40;

/// Whether the harness steers around a known defect while it is open, so that fuzzing can look
/// for others: the mask keeps the values passed to fmi2SetContinuousStates and the seeds within
/// +-1e6 (`steer`). False: none is open. Each defect fixed keeps a reproducer in the corpus
/// (corpus/fmi2_calls/repro-*), replayed by tests/fuzz_replay.rs:
/// - repro-doStep-tc-plus-h-overflows: fmi2DoStep with tc + h overflowing to +inf must be an
///   error, not fmi2OK with fmi2LastSuccessfulTime = +inf;
/// - repro-me-huge-states-*, repro-dd-seed-overflow: Model Exchange states fmi2SetContinuousStates
///   accepts (any finite x, e.g. 8.99e307 for every state) or a seed (1.8e308) for which
///   fmi2GetReal (energy) or fmi2GetDirectionalDerivative overflows to NaN or infinity must give
///   fmi2Discard, the value written, not fmi2OK;
/// - repro-underflowing-mass-matrix: a beam length of 7.3e-304 m, inside its range, must be
///   fmi2Error naming the rule, not a panic.
pub const MASK_KNOWN_FINDINGS: bool = false;

const OK: c_int = 0;
const ERROR: c_int = 3;
const FATAL: c_int = 4;
const ME: c_int = 0;
const CS: c_int = 1;

// ---------------------------------------------------------------------------------------------
// Input decoding: a byte cursor that yields zeros once the data is exhausted.

pub struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Bytes<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Bytes { data, pos: 0 }
    }
    fn done(&self) -> bool {
        self.pos >= self.data.len()
    }
    fn u8(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    fn u64(&mut self) -> u64 {
        (self.u32() as u64) | ((self.u32() as u64) << 32)
    }
    fn bool(&mut self) -> bool {
        self.u8() & 1 == 1
    }
    /// An index below n (n > 0).
    fn below(&mut self, n: usize) -> usize {
        self.u8() as usize % n
    }
    /// A few raw bytes for strings and serialized-state mutations.
    fn take(&mut self, n: usize) -> &'a [u8] {
        let start = self.pos.min(self.data.len());
        let end = (start + n).min(self.data.len());
        self.pos = start + n;
        &self.data[start..end]
    }

    /// A Real: mostly near `typical`, often a special value, sometimes arbitrary bits.
    fn real(&mut self, typical: f64) -> f64 {
        const SPECIAL: [f64; 16] = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            1e300,
            -1e300,
            1e-300,
            1e15,
            0.5,
        ];
        match self.u8() % 8 {
            0 | 1 => typical,
            2 => typical * (1.0 + (self.u8() as f64 - 128.0) / 64.0),
            3 => typical * 10f64.powi(self.u8() as i32 % 40 - 20),
            4 | 5 => SPECIAL[self.below(SPECIAL.len())],
            6 => (self.u16() as f64 - 32768.0) / 1024.0,
            _ => f64::from_bits(self.u64()),
        }
    }

    fn integer(&mut self) -> c_int {
        const SPECIAL: [c_int; 8] = [0, 1, 2, 3, -1, 4, c_int::MIN, c_int::MAX];
        match self.u8() % 4 {
            0..=2 => SPECIAL[self.below(SPECIAL.len())],
            _ => self.u32() as c_int,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The logger: the library's Recorder, which also records breaches of the logger's contract.

/// The callbacks of one instance: the Recorder's, without a logger for `with_logger = false`.
fn callbacks(log: &Recorder, with_logger: bool) -> Box<CallbackFunctions> {
    let mut cb = log.callbacks();
    if !with_logger {
        cb.logger = None;
    }
    Box::new(cb)
}

/// Asserts that the logger's contract held, and that every message came from the instance
/// `name` (when known: this recorder is that instance's componentEnvironment); returns the last
/// message, prints the messages when tracing, and clears the recorder.
fn drain(log: &Recorder, name: Option<&str>, trace: bool) -> Option<String> {
    let violations = log.violations();
    assert!(
        violations.is_empty(),
        "FINDING: the logger was called against its contract: {violations:?}"
    );
    assert_eq!(
        Recorder::stray_calls(),
        0,
        "FINDING: the logger got a NULL or foreign componentEnvironment"
    );
    let entries = log.entries();
    for e in &entries {
        if trace {
            eprintln!("  [log {} {}] {}", e.status, e.category, e.message);
        }
        if let Some(name) = name {
            assert_eq!(
                e.instance, name,
                "FINDING: a message of another instance reached this instance's environment: {e:?}"
            );
        }
    }
    log.clear();
    entries.last().map(|e| e.message.clone())
}

// ---------------------------------------------------------------------------------------------
// The harness state.

struct Slot {
    c: *mut c_void,
    interface: &'static Interface,
    /// fmi2ModelExchange (ME) or fmi2CoSimulation (CS).
    kind: c_int,
    /// The instanceName it was made with: the logger's instanceName argument.
    name: String,
    log: Box<Recorder>,
    /// The last message the logger got (the recorder is cleared after each operation).
    last: String,
    _callbacks: Box<CallbackFunctions>,
    /// Live FMU states of this instance.
    states: Vec<*mut c_void>,
    /// The instance's time as far as the harness knows (valid tc for fmi2DoStep, the time of
    /// fmi2SetTime).
    time: f64,
}

impl Slot {
    fn nx(&self) -> usize {
        self.interface.states.len()
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        // The FMU must release every FMU state it still holds (a sanitizer checks for leaks).
        fmi2FreeInstance(self.c);
    }
}

struct World {
    slots: Vec<Option<Slot>>,
    /// Handles freed by fmi2FreeFMUstate or made by instances since freed; passing one is a
    /// stale handle (the FMU looks handles up, it never dereferences them).
    stale: Vec<*mut c_void>,
    /// Serialized states of any instance and model.
    blobs: Vec<Vec<u8>>,
    big_steps: usize,
    trace: bool,
    /// Steer around the known findings (MASK_KNOWN_FINDINGS).
    mask: bool,
}

/// The vectors of the Model Exchange getters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Vector {
    States,
    Nominals,
    Derivatives,
    EventIndicators,
}

const INTERFACES: [&Interface; 2] = [&flexible_arm::INTERFACE, &arm_controller::INTERFACE];

fn check_status(w: &World, slot: Option<&Slot>, what: &str, s: c_int) -> c_int {
    if w.trace {
        eprintln!("  -> {s}");
    }
    assert!(
        (0..=4).contains(&s),
        "{what} returned status {s}, outside 0..=4"
    );
    if s == FATAL {
        let last = slot
            .and_then(|s| s.log.entries().last().map(|e| e.message.clone()))
            .unwrap_or_default();
        panic!("FINDING: {what} returned fmi2Fatal; last log message: {last:?}");
    }
    s
}

fn assert_finite(what: &str, vrs: &[u32], values: &[f64]) {
    for (vr, v) in vrs.iter().zip(values) {
        assert!(
            v.is_finite(),
            "FINDING: {what} returned fmi2OK with vr {vr} = {v}"
        );
    }
}

impl World {
    fn pick_slot(&mut self, b: &mut Bytes) -> usize {
        b.below(MAX_INSTANCES)
    }

    fn component(&self, i: usize) -> *mut c_void {
        self.slots[i].as_ref().map_or(null_mut(), |s| s.c)
    }

    /// Value references: mostly ones the model declares, some of the other model, some random.
    fn vr(&self, b: &mut Bytes, interface: &Interface) -> u32 {
        match b.u8() % 16 {
            0..=11 => interface.variables[b.below(interface.variables.len())].vr,
            12 | 13 => {
                let other = INTERFACES[b.below(2)];
                other.variables[b.below(other.variables.len())].vr
            }
            14 => [u32::MAX, 9999, 1 << 31, 5][b.below(4)],
            _ => b.u32(),
        }
    }

    fn vrs(&self, b: &mut Bytes, interface: &Interface) -> Vec<u32> {
        let n = match b.u8() % 8 {
            0 => 0,
            1..=4 => 1,
            5 | 6 => 2 + b.below(4),
            _ => interface.variables.len(),
        };
        if n == interface.variables.len() && b.bool() {
            return interface.variables.iter().map(|v| v.vr).collect();
        }
        (0..n).map(|_| self.vr(b, interface)).collect()
    }

    fn typical(interface: &Interface, vr: u32) -> f64 {
        interface
            .find(BaseType::Real, vr)
            .and_then(|v| match v.start {
                Some(flexarm_fmu::interface::Start::Number(x)) => Some(x),
                _ => None,
            })
            .filter(|x| *x != 0.0)
            .unwrap_or(1.0)
    }

    fn time_vr(interface: &Interface) -> Option<u32> {
        interface
            .variables
            .iter()
            .find(|v| v.causality == Causality::Independent)
            .map(|v| v.vr)
    }

    fn one(&mut self, b: &mut Bytes) {
        let op = b.u8() % OPS;
        let i = self.pick_slot(b);
        if self.trace {
            eprintln!("op {op} on slot {i}");
        }
        match op {
            0 | 1 => self.instantiate(b, i),
            2 => {
                // fmi2FreeInstance (also of NULL).
                if let Some(slot) = self.slots[i].take() {
                    self.stale.extend(slot.states.iter().copied());
                    drop(slot);
                } else {
                    fmi2FreeInstance(null_mut());
                }
            }
            3 => {
                let (tol_def, tol, start, stop_def, stop) = if b.u8() % 4 == 0 {
                    (
                        b.u8() as c_int % 3,
                        b.real(1e-6),
                        b.real(0.0),
                        b.u8() as c_int % 3,
                        b.real(10.0),
                    )
                } else {
                    let start = [0.0, 1.0, -5.0, 1e6][b.below(4)];
                    (
                        b.bool() as c_int,
                        [1e-4, 1e-6, 1e-8][b.below(3)],
                        start,
                        b.bool() as c_int,
                        start + [1.0, 10.0, 0.05][b.below(3)],
                    )
                };
                let c = self.component(i);
                if self.trace {
                    eprintln!("  fmi2SetupExperiment({tol_def}, {tol:e}, {start:e}, {stop_def}, {stop:e})");
                }
                let s = fmi2SetupExperiment(c, tol_def, tol, start, stop_def, stop);
                self.check(i, "fmi2SetupExperiment", s);
                if s == OK {
                    if let Some(slot) = self.slots[i].as_mut() {
                        slot.time = start;
                    }
                    if tol_def != 0 && tol < 1e-9 {
                        self.big_steps += 1;
                    }
                }
            }
            4 => {
                let s = fmi2EnterInitializationMode(self.component(i));
                self.check(i, "fmi2EnterInitializationMode", s);
            }
            5 => {
                let s = fmi2ExitInitializationMode(self.component(i));
                self.check(i, "fmi2ExitInitializationMode", s);
            }
            6 | 7 | 8 => self.do_step(b, i),
            9 | 10 => self.get_real(b, i),
            11 | 12 | 13 => self.set_real(b, i),
            14 => self.integers(b, i),
            15 => self.booleans_strings(b, i),
            16 | 17 => self.get_state(b, i),
            18 => self.set_state(b, i),
            19 => self.free_state(b, i),
            20 | 21 => self.serialize(b, i),
            22 | 23 => self.deserialize(b, i),
            24 => {
                let s = fmi2Reset(self.component(i));
                self.check(i, "fmi2Reset", s);
            }
            25 => {
                let s = fmi2Terminate(self.component(i));
                self.check(i, "fmi2Terminate", s);
            }
            26 => self.debug_logging(b, i),
            27 | 47 => self.directional_derivative(b, i),
            28 => self.unsupported(b, i),
            29 => self.status(b, i),
            30 => {
                assert_eq!(fmu_string(fmi2GetVersion()).as_deref(), Some(&b"2.0"[..]));
                assert_eq!(
                    fmu_string(fmi2GetTypesPlatform()).as_deref(),
                    Some(&b"default"[..])
                );
            }
            31 => {
                // A typical Co-Simulation master step: set an input, step, read the outputs.
                self.set_real(b, i);
                self.do_step(b, i);
                self.get_real(b, i);
            }
            32 => self.simple(i, "fmi2EnterEventMode", fmi2EnterEventMode),
            33 => {
                self.new_discrete_states(b, i);
            }
            34 => self.simple(
                i,
                "fmi2EnterContinuousTimeMode",
                fmi2EnterContinuousTimeMode,
            ),
            35 => {
                self.completed_integrator_step(b, i);
            }
            36 => self.set_time(b, i),
            37 | 38 => self.set_continuous_states(b, i),
            39 => self.get_vector(b, i, Vector::States),
            40 => self.get_vector(b, i, Vector::Nominals),
            41 => self.get_vector(b, i, Vector::Derivatives),
            42 => self.get_vector(b, i, Vector::EventIndicators),
            43..=45 | 49 => self.me_step(b, i),
            46 => self.event_iteration(b, i),
            48 => self.initialize(b, i),
            _ => unreachable!("op {op} >= OPS"),
        }
        self.after_op();
    }

    /// After every operation: the logger's contract held for every instance.
    fn after_op(&mut self) {
        for slot in self.slots.iter_mut().flatten() {
            if let Some(last) = drain(&slot.log, Some(&slot.name), self.trace) {
                slot.last = last;
            }
        }
    }

    fn simple(&mut self, i: usize, what: &str, f: fn(Fmi2Component) -> Fmi2Status) {
        let s = f(self.component(i));
        self.check(i, what, s);
    }

    /// With the mask (MASK_KNOWN_FINDINGS): a finite value beyond +-1e6 becomes +-1e6.
    fn steer(&self, v: f64) -> f64 {
        if self.mask && v.is_finite() && v.abs() > 1e6 {
            1e6f64.copysign(v)
        } else {
            v
        }
    }

    fn check(&self, i: usize, what: &str, s: c_int) -> c_int {
        check_status(self, self.slots[i].as_ref(), what, s)
    }

    fn instantiate(&mut self, b: &mut Bytes, i: usize) {
        if let Some(old) = self.slots[i].take() {
            self.stale.extend(old.states.iter().copied());
        }
        let which = b.u8() % 16;
        // Even: the plant, odd: the controller; 8..=11 with 1, 3 or 8 modes (generated descriptions).
        let interface = match which {
            8..=11 => {
                let n = [1, 3, 8][b.below(3)];
                [FLEXIBLE_ARM_MODES[n - 1], ARM_CONTROLLER_MODES[n - 1]][(which & 1) as usize]
            }
            _ => INTERFACES[(which & 1) as usize],
        };
        let guid = match which {
            0..=11 => Some(CString::new(interface.guid).unwrap()),
            12 => Some(CString::new("{00000000-0000-0000-0000-000000000000}").unwrap()),
            13 => Some(CString::new(&interface.guid[..interface.guid.len() - 1]).unwrap()),
            14 => Some(CString::new("").unwrap()),
            _ => None,
        };
        let name_kind = b.u8() % 16;
        let name = match name_kind {
            0 => None,
            1 => Some(CString::new("").unwrap()),
            2 => Some(CString::new(b"\xff\xfe bad utf-8 %s%n".to_vec()).unwrap()),
            3 => Some(CString::new("a name with %s %d %n and \"quotes\"").unwrap()),
            _ => Some(CString::new(format!("instance{i}")).unwrap()),
        };
        let fmu_type = match b.u8() % 16 {
            0 => 2,
            1 => -1,
            2 => b.u32() as c_int,
            3..=9 => CS,
            _ => ME,
        };
        let known_type = fmu_type == ME || fmu_type == CS;
        let resource_kind = b.u8() % 4;
        let resource = match resource_kind {
            0 => None,
            1 => Some(CString::new("").unwrap()),
            _ => Some(CString::new("file:///tmp/flexarm-fuzz/resources").unwrap()),
        };
        let callbacks_kind = b.u8() % 16;
        let logging_on = b.u8() as c_int % 3;
        let visible = b.u8() as c_int % 2;

        let log: Box<Recorder> = Box::default();
        let cb = callbacks(&log, callbacks_kind != 1);
        let functions: *const CallbackFunctions = if callbacks_kind == 0 { null() } else { &*cb };
        let p = |s: &Option<CString>| s.as_ref().map_or(null(), |s| s.as_ptr());
        let c = fmi2Instantiate(
            p(&name),
            fmu_type,
            p(&guid),
            p(&resource),
            functions,
            visible,
            logging_on,
        );
        // The resource location is not required (the FMUs ship none; fmpy passes NULL).
        let must_work = which <= 11 && name_kind >= 3 && known_type && callbacks_kind > 1;
        let must_fail = which > 11 || name_kind <= 1 || !known_type || callbacks_kind <= 1;
        let last = drain(&log, None, self.trace);
        if must_fail {
            assert!(c.is_null(), "FINDING: fmi2Instantiate accepted a refused argument combination (guid kind {which}, name kind {name_kind}, fmuType {fmu_type}, callbacks kind {callbacks_kind})");
            if callbacks_kind > 1 {
                assert!(
                    last.is_some(),
                    "fmi2Instantiate refused without a logged reason"
                );
            }
        }
        if must_work {
            assert!(
                !c.is_null(),
                "fmi2Instantiate refused a valid instance (fmuType {fmu_type}): {last:?}"
            );
        }
        if c.is_null() {
            return;
        }
        // The instance name is copied: the FMU must not keep our CString.
        let name = name.map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        drop(guid);
        drop(resource);
        self.slots[i] = Some(Slot {
            c,
            interface,
            kind: fmu_type,
            name,
            log,
            last: last.unwrap_or_default(),
            _callbacks: cb,
            states: Vec::new(),
            time: 0.0,
        });
    }

    /// The instance's interface, or for a NULL component either (taking one byte).
    fn interface_of(&self, b: &mut Bytes, i: usize) -> &'static Interface {
        match &self.slots[i] {
            Some(slot) => slot.interface,
            None => INTERFACES[b.below(2)],
        }
    }

    fn current_time(&mut self, i: usize) -> f64 {
        let Some(slot) = self.slots[i].as_mut() else {
            return 0.0;
        };
        if let Some(vr) = Self::time_vr(slot.interface) {
            let mut t = f64::NAN;
            if fmi2GetReal(slot.c, &vr, 1, &mut t) == OK && t.is_finite() {
                slot.time = t;
            }
        }
        slot.time
    }

    fn do_step(&mut self, b: &mut Bytes, i: usize) {
        let time = self.current_time(i);
        let tc = match b.u8() % 16 {
            0..=11 => time,
            12 => time + time.abs().max(1.0) * 1e-10, // within the documented tolerance
            13 => time + 1e-3,
            14 => time - 1.0,
            _ => b.real(time),
        };
        let mut h = match b.u8() % 16 {
            0..=5 => 1e-3,
            6 | 7 => 1e-2,
            8 => 0.1,
            9 => 0.0,
            10 => -1e-3,
            11 => [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][b.below(3)],
            12 => 1e-300,
            13 => [1.0, 10.0, 1e3, 1e300][b.below(4)],
            _ => b.real(1e-3),
        };
        let big = h.is_finite() && h > 0.5;
        if big {
            if self.big_steps >= MAX_BIG_STEPS {
                h = 1e-3;
            } else {
                self.big_steps += 1;
            }
        }
        let no_prior = b.u8() as c_int % 3;
        let c = self.component(i);
        if self.trace {
            eprintln!("  fmi2DoStep(tc = {tc:e}, h = {h:e}, noSetFMUStatePriorToCurrentPoint = {no_prior})");
        }
        let s = fmi2DoStep(c, tc, h, no_prior);
        self.check(i, "fmi2DoStep", s);
        if let Some(slot) = self.slots[i].as_mut() {
            if s == OK {
                slot.time = tc + h;
            } else if s == 2 {
                let mut t = f64::NAN;
                let rs = fmi2GetRealStatus(c, 2, &mut t);
                assert!((0..=4).contains(&rs) && rs != FATAL);
                if rs == OK {
                    assert!(t.is_finite(), "FINDING: fmi2LastSuccessfulTime = {t}");
                    slot.time = t;
                }
            }
        }
    }

    fn get_real(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let vrs = self.vrs(b, interface);
        let mut values = vec![f64::NAN; vrs.len()];
        let c = self.component(i);
        let s = if vrs.is_empty() && b.bool() {
            fmi2GetReal(c, null(), 0, null_mut())
        } else {
            fmi2GetReal(c, vrs.as_ptr(), vrs.len(), values.as_mut_ptr())
        };
        self.check(i, "fmi2GetReal", s);
        if s == OK {
            for (vr, v) in vrs.iter().zip(&values) {
                assert!(
                    v.is_finite(),
                    "FINDING: fmi2GetReal returned fmi2OK with vr {vr} = {v} (last log {:?})",
                    self.last_message(i)
                );
            }
        }
    }

    fn set_real(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let vrs = self.vrs(b, interface);
        let values: Vec<f64> = vrs
            .iter()
            .map(|&vr| b.real(Self::typical(interface, vr)))
            .collect();
        let c = self.component(i);
        if self.trace {
            eprintln!("  fmi2SetReal({vrs:?}, {values:?})");
        }
        let s = if vrs.is_empty() && b.bool() {
            fmi2SetReal(c, null(), 0, null())
        } else {
            fmi2SetReal(c, vrs.as_ptr(), vrs.len(), values.as_ptr())
        };
        self.check(i, "fmi2SetReal", s);
    }

    fn integers(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let vrs = self.vrs(b, interface);
        let c = self.component(i);
        if b.bool() {
            let mut values = vec![-7; vrs.len()];
            let s = fmi2GetInteger(c, vrs.as_ptr(), vrs.len(), values.as_mut_ptr());
            self.check(i, "fmi2GetInteger", s);
        } else {
            let values: Vec<c_int> = vrs.iter().map(|_| b.integer()).collect();
            let s = if vrs.is_empty() && b.bool() {
                fmi2SetInteger(c, null(), 0, null())
            } else {
                fmi2SetInteger(c, vrs.as_ptr(), vrs.len(), values.as_ptr())
            };
            self.check(i, "fmi2SetInteger", s);
        }
    }

    fn booleans_strings(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let vrs = self.vrs(b, interface);
        let n = vrs.len();
        let c = self.component(i);
        let null_arrays = n == 0 && b.bool();
        let vp = if null_arrays { null() } else { vrs.as_ptr() };
        let strings: Vec<CString> = (0..n)
            .map(|k| CString::new(format!("s{k} %s")).unwrap())
            .collect();
        let string_ptrs: Vec<*const c_char> = strings.iter().map(|s| s.as_ptr()).collect();
        let (what, s) = match b.u8() % 4 {
            0 => {
                let mut v = vec![0 as c_int; n];
                let p = if null_arrays {
                    null_mut()
                } else {
                    v.as_mut_ptr()
                };
                ("fmi2GetBoolean", fmi2GetBoolean(c, vp, n, p))
            }
            1 => {
                let v: Vec<c_int> = (0..n).map(|_| b.integer()).collect();
                let p = if null_arrays { null() } else { v.as_ptr() };
                ("fmi2SetBoolean", fmi2SetBoolean(c, vp, n, p))
            }
            2 => {
                let mut v = vec![null::<c_char>(); n];
                let p = if null_arrays {
                    null_mut()
                } else {
                    v.as_mut_ptr()
                };
                let s = fmi2GetString(c, vp, n, p);
                if s == OK {
                    for q in v {
                        assert!(!q.is_null(), "fmi2GetString returned OK and a NULL string");
                    }
                }
                ("fmi2GetString", s)
            }
            _ => {
                let p = if null_arrays {
                    null()
                } else {
                    string_ptrs.as_ptr()
                };
                ("fmi2SetString", fmi2SetString(c, vp, n, p))
            }
        };
        self.check(i, what, s);
    }

    /// A state handle: mostly a live one of this instance, sometimes stale, foreign or NULL.
    fn handle(&self, b: &mut Bytes, i: usize) -> *mut c_void {
        let own = self.slots[i].as_ref().map_or(&[][..], |s| &s.states[..]);
        match b.u8() % 8 {
            0..=4 if !own.is_empty() => own[b.below(own.len())],
            5 if !self.stale.is_empty() => self.stale[b.below(self.stale.len())],
            6 => {
                let foreign: Vec<_> = self
                    .slots
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| *k != i)
                    .filter_map(|(_, s)| s.as_ref())
                    .flat_map(|s| s.states.iter().copied())
                    .collect();
                if foreign.is_empty() {
                    null_mut()
                } else {
                    foreign[b.below(foreign.len())]
                }
            }
            _ => null_mut(),
        }
    }

    fn remember(&mut self, i: usize, h: *mut c_void) {
        if h.is_null() {
            return;
        }
        if let Some(slot) = self.slots[i].as_mut() {
            if !slot.states.contains(&h) {
                slot.states.push(h);
            }
        }
        self.stale.retain(|&x| x != h);
    }

    fn get_state(&mut self, b: &mut Bytes, i: usize) {
        let c = self.component(i);
        if b.u8() % 16 == 0 {
            let s = fmi2GetFMUstate(c, null_mut());
            self.check(i, "fmi2GetFMUstate(NULL)", s);
            return;
        }
        // A NULL slot makes a new state; a non-NULL one is overwritten (2.1.8).
        let mut h = if b.u8() % 4 == 0 {
            self.handle(b, i)
        } else {
            null_mut()
        };
        let before = h;
        let s = fmi2GetFMUstate(c, &mut h);
        self.check(i, "fmi2GetFMUstate", s);
        if s == OK {
            assert!(!h.is_null(), "fmi2GetFMUstate returned OK and a NULL state");
            if !before.is_null() {
                assert_eq!(h, before, "fmi2GetFMUstate moved an existing state");
            }
            self.remember(i, h);
        }
    }

    fn set_state(&mut self, b: &mut Bytes, i: usize) {
        let h = self.handle(b, i);
        let s = fmi2SetFMUstate(self.component(i), h);
        self.check(i, "fmi2SetFMUstate", s);
    }

    fn free_state(&mut self, b: &mut Bytes, i: usize) {
        let c = self.component(i);
        if b.u8() % 16 == 0 {
            let s = fmi2FreeFMUstate(c, null_mut());
            self.check(i, "fmi2FreeFMUstate(NULL)", s);
            return;
        }
        let mut h = self.handle(b, i);
        let before = h;
        let s = fmi2FreeFMUstate(c, &mut h);
        self.check(i, "fmi2FreeFMUstate", s);
        if s == OK && !before.is_null() {
            assert!(
                h.is_null(),
                "fmi2FreeFMUstate returned OK but did not clear the handle"
            );
            if let Some(slot) = self.slots[i].as_mut() {
                slot.states.retain(|&x| x != before);
            }
            self.stale.push(before);
        }
    }

    fn serialize(&mut self, b: &mut Bytes, i: usize) {
        let c = self.component(i);
        let h = self.handle(b, i);
        let mut size = usize::MAX;
        let s = if b.u8() % 16 == 0 {
            fmi2SerializedFMUstateSize(c, h, null_mut())
        } else {
            fmi2SerializedFMUstateSize(c, h, &mut size)
        };
        self.check(i, "fmi2SerializedFMUstateSize", s);
        let (buf_len, pass_null) = if s == OK {
            assert!(
                size > 0 && size < 1 << 20,
                "fmi2SerializedFMUstateSize = {size}"
            );
            match b.u8() % 8 {
                0 => (size - 1, false),
                1 => (0, true),
                2 => (size + 17, false),
                _ => (size, false),
            }
        } else {
            (b.below(200), false)
        };
        let mut buf = vec![0xa5u8; buf_len];
        let p = if pass_null {
            null_mut()
        } else {
            buf.as_mut_ptr() as *mut c_char
        };
        let s2 = fmi2SerializeFMUstate(c, h, p, buf_len);
        self.check(i, "fmi2SerializeFMUstate", s2);
        if s2 == OK && s == OK {
            assert!(
                buf_len >= size,
                "fmi2SerializeFMUstate accepted a short buffer"
            );
            buf.truncate(size);
            if self.blobs.len() < 8 {
                self.blobs.push(buf);
            } else {
                let k = b.below(8);
                self.blobs[k] = buf;
            }
        }
    }

    fn deserialize(&mut self, b: &mut Bytes, i: usize) {
        let c = self.component(i);
        let (mut bytes, pristine) = if self.blobs.is_empty() || b.u8() % 8 == 0 {
            let n = b.below(256);
            (b.take(n).to_vec(), false)
        } else {
            (self.blobs[b.below(self.blobs.len())].clone(), true)
        };
        let mut mutated = false;
        let mutations = b.u8() % 4;
        for _ in 0..mutations {
            if bytes.is_empty() {
                break;
            }
            mutated = true;
            match b.u8() % 6 {
                0 => {
                    let k = b.u16() as usize % bytes.len();
                    bytes[k] ^= 1 << (b.u8() % 8);
                }
                1 => {
                    let k = b.u16() as usize % bytes.len();
                    bytes[k] = b.u8();
                }
                2 => {
                    let k = b.u16() as usize % (bytes.len() + 1);
                    bytes.truncate(k);
                }
                3 => {
                    let extra = b.below(16);
                    let tail = b.take(extra).to_vec();
                    bytes.extend_from_slice(&tail);
                }
                4 => {
                    // Overwrite 8 bytes with a chosen f64 (reaches the model's own checks).
                    let k = b.u16() as usize % bytes.len();
                    let v = b.real(1.0).to_le_bytes();
                    for (j, x) in v.iter().enumerate() {
                        if let Some(slot) = bytes.get_mut(k + j) {
                            *slot = *x;
                        }
                    }
                }
                _ => {
                    // Overwrite a byte and recompute the checksum, so that corrupt contents
                    // get past the checksum to the parser and the plausibility checks.
                    if bytes.len() > 8 {
                        let body = bytes.len() - 8;
                        let k = b.u16() as usize % body;
                        bytes[k] = b.u8();
                        let sum = flexarm_fmu::byte_codec::checksum(&bytes[..body]);
                        bytes[body..].copy_from_slice(&sum.to_le_bytes());
                    }
                }
            }
        }
        let mut h = if b.u8() % 4 == 0 {
            self.handle(b, i)
        } else {
            null_mut()
        };
        let s = if b.u8() % 32 == 0 {
            fmi2DeSerializeFMUstate(c, bytes.as_ptr() as *const c_char, bytes.len(), null_mut())
        } else if bytes.is_empty() && b.bool() {
            fmi2DeSerializeFMUstate(c, null(), 0, &mut h)
        } else {
            fmi2DeSerializeFMUstate(c, bytes.as_ptr() as *const c_char, bytes.len(), &mut h)
        };
        self.check(i, "fmi2DeSerializeFMUstate", s);
        if s == OK {
            self.remember(i, h);
        }
        let _ = (pristine, mutated);
    }

    fn debug_logging(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let n = b.below(7);
        let names: Vec<CString> = (0..n)
            .map(|_| match b.u8() % 8 {
                0..=4 => {
                    CString::new(interface.log_categories[b.below(interface.log_categories.len())])
                        .unwrap()
                }
                5 => CString::new("logAll").unwrap(),
                6 => CString::new(b"\xc3\x28".to_vec()).unwrap(),
                _ => {
                    let raw: Vec<u8> = b.take(6).iter().map(|&x| x.max(1)).collect();
                    CString::new(raw).unwrap()
                }
            })
            .collect();
        let mut ptrs: Vec<*const c_char> = names.iter().map(|s| s.as_ptr()).collect();
        if n > 0 && b.u8() % 16 == 0 {
            ptrs[0] = null();
        }
        let on = b.u8() as c_int % 3;
        let c = self.component(i);
        let s = if n == 0 && b.bool() {
            fmi2SetDebugLogging(c, on, 0, null())
        } else {
            fmi2SetDebugLogging(c, on, ptrs.len(), ptrs.as_ptr())
        };
        self.check(i, "fmi2SetDebugLogging", s);
    }

    /// The Co-Simulation functions these FMUs do not support (canInterpolateInputs,
    /// maxOutputDerivativeOrder = 0, synchronous fmi2DoStep).
    fn unsupported(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let vrs = self.vrs(b, interface);
        let n = vrs.len();
        let orders = vec![1 as c_int; n];
        let values = vec![0.5f64; n];
        let mut out = vec![f64::NAN; n];
        let c = self.component(i);
        let (what, s) = match b.u8() % 3 {
            0 => (
                "fmi2SetRealInputDerivatives",
                fmi2SetRealInputDerivatives(c, vrs.as_ptr(), n, orders.as_ptr(), values.as_ptr()),
            ),
            1 => {
                let s = fmi2GetRealOutputDerivatives(
                    c,
                    vrs.as_ptr(),
                    n,
                    orders.as_ptr(),
                    out.as_mut_ptr(),
                );
                if s == OK {
                    assert_finite("fmi2GetRealOutputDerivatives", &vrs, &out);
                }
                ("fmi2GetRealOutputDerivatives", s)
            }
            _ => ("fmi2CancelStep", fmi2CancelStep(c)),
        };
        self.check(i, what, s);
    }

    /// The last message the logger got for slot i, this operation's included.
    fn last_message(&self, i: usize) -> String {
        self.slots[i].as_ref().map_or_else(String::new, |s| {
            s.log
                .entries()
                .last()
                .map_or_else(|| s.last.clone(), |e| e.message.clone())
        })
    }

    /// A value reference for fmi2GetDirectionalDerivative: mostly a state, derivative, input or
    /// output of the model, sometimes any (see `vr`).
    fn dd_vr(&self, b: &mut Bytes, interface: &Interface) -> u32 {
        let outputs: Vec<u32> = interface
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .map(|v| v.vr)
            .collect();
        let list: &[u32] = match b.u8() % 8 {
            0 | 1 => interface.states,
            2 | 3 => interface.derivatives,
            4 | 5 => interface.inputs,
            6 => &outputs,
            _ => &[],
        };
        if list.is_empty() {
            self.vr(b, interface)
        } else {
            list[b.below(list.len())]
        }
    }

    /// fmi2GetDirectionalDerivative: unknowns mostly derivatives and outputs, knowns mostly
    /// states and inputs (the allowed ones for ME; CS allows only inputs as knowns).
    fn directional_derivative(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let outputs: Vec<u32> = interface
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Output && v.ty.base() == BaseType::Real)
            .map(|v| v.vr)
            .collect();
        let unknowns: Vec<u32> = match b.u8() % 8 {
            0 => Vec::new(),
            1..=4 => vec![self.dd_vr(b, interface)],
            5 => (0..2 + b.below(4))
                .map(|_| self.dd_vr(b, interface))
                .collect(),
            6 => interface.derivatives.to_vec(),
            _ => [interface.derivatives, &outputs].concat(),
        };
        let knowns: Vec<u32> = match b.u8() % 8 {
            0 => Vec::new(),
            1..=4 => vec![self.dd_vr(b, interface)],
            5 => (0..2 + b.below(4))
                .map(|_| self.dd_vr(b, interface))
                .collect(),
            6 => interface.inputs.to_vec(),
            _ => [interface.states, interface.inputs].concat(),
        };
        let seeds: Vec<f64> = knowns
            .iter()
            .map(|_| match b.u8() % 8 {
                0..=5 => [1.0, -1.0, 0.5, 0.0, 2.0, 1e-3][b.below(6)],
                _ => {
                    let v = b.real(1.0);
                    self.steer(v)
                }
            })
            .collect();
        let mut out = vec![f64::NAN; unknowns.len()];
        // Rarely a NULL array of length > 0 (refused with fmi2Error).
        let null_kind = if b.u8() % 32 == 0 { 1 + b.below(4) } else { 0 };
        let pu = if null_kind == 1 {
            null()
        } else {
            unknowns.as_ptr()
        };
        let pk = if null_kind == 2 {
            null()
        } else {
            knowns.as_ptr()
        };
        let ps = if null_kind == 3 {
            null()
        } else {
            seeds.as_ptr()
        };
        let po = if null_kind == 4 {
            null_mut()
        } else {
            out.as_mut_ptr()
        };
        let c = self.component(i);
        if self.trace {
            eprintln!(
                "  fmi2GetDirectionalDerivative(unknowns {unknowns:?}, knowns {knowns:?}, seeds {seeds:?})"
            );
        }
        let s = fmi2GetDirectionalDerivative(c, pu, unknowns.len(), pk, knowns.len(), ps, po);
        self.check(i, "fmi2GetDirectionalDerivative", s);
        let broken = match null_kind {
            1 | 4 => !unknowns.is_empty(),
            2 | 3 => !knowns.is_empty(),
            _ => false,
        };
        if broken {
            assert_eq!(
                s, ERROR,
                "FINDING: fmi2GetDirectionalDerivative with a NULL array returned {s}"
            );
        }
        if s == OK {
            if self.trace {
                eprintln!("  = {out:?}");
            }
            if seeds.iter().all(|v| v.is_finite()) {
                for (vr, v) in unknowns.iter().zip(&out) {
                    assert!(
                        v.is_finite(),
                        "FINDING: fmi2GetDirectionalDerivative returned fmi2OK with d{vr} = {v} for the finite seeds {seeds:?} of {knowns:?}"
                    );
                }
            }
        }
    }

    /// A vector length for an ME call: mostly the model's, sometimes another (fmi2Error).
    fn length(&self, b: &mut Bytes, expected: usize) -> usize {
        match b.u8() % 16 {
            0..=11 => expected,
            12 => expected + 1,
            13 => expected.saturating_sub(1).max((expected == 0) as usize),
            14 => INTERFACES[b.below(2)].states.len(),
            _ => b.below(MAX_VECTOR + 1),
        }
    }

    /// The model's nx: the instance's, or either model's for a NULL component.
    fn nx(&self, b: &mut Bytes, i: usize) -> usize {
        self.interface_of(b, i).states.len()
    }

    fn set_time(&mut self, b: &mut Bytes, i: usize) {
        let time = self.slots[i].as_ref().map_or(0.0, |s| s.time);
        let t = match b.u8() % 16 {
            0..=7 => time + 1e-3,
            8 => time,
            9 => time + 0.1,
            10 => time - 1e-3,
            11 => [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][b.below(3)],
            12 => time + 1e300,
            _ => b.real(time),
        };
        if self.trace {
            eprintln!("  fmi2SetTime({t:e})");
        }
        let s = fmi2SetTime(self.component(i), t);
        self.check(i, "fmi2SetTime", s);
        if s == OK {
            assert!(t.is_finite(), "FINDING: fmi2SetTime({t}) returned fmi2OK");
            if let Some(slot) = self.slots[i].as_mut() {
                slot.time = t;
            }
        }
    }

    fn set_continuous_states(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let expected = interface.states.len();
        let n = self.length(b, expected);
        let x: Vec<f64> = (0..n)
            .map(|k| {
                let v = b.real(interface.nominals.get(k).copied().unwrap_or(1.0));
                self.steer(v)
            })
            .collect();
        let pass_null = n > 0 && b.u8() % 32 == 0;
        let c = self.component(i);
        if self.trace {
            eprintln!("  fmi2SetContinuousStates({x:?}, nx = {n}, NULL {pass_null})");
        }
        let p = if pass_null { null() } else { x.as_ptr() };
        let s = fmi2SetContinuousStates(c, p, n);
        self.check(i, "fmi2SetContinuousStates", s);
        if n != expected || pass_null {
            assert_eq!(
                s, ERROR,
                "FINDING: fmi2SetContinuousStates with nx = {n} (the model has {expected}, NULL {pass_null}) returned {s}"
            );
        }
        if s == OK {
            assert!(
                x.iter().all(|v| v.is_finite()),
                "FINDING: fmi2SetContinuousStates({x:?}) returned fmi2OK"
            );
            // The states read back are the ones set.
            let mut back = vec![f64::NAN; n];
            let s2 = fmi2GetContinuousStates(c, back.as_mut_ptr(), n);
            self.check(i, "fmi2GetContinuousStates", s2);
            assert_eq!(
                s2, OK,
                "fmi2GetContinuousStates after fmi2SetContinuousStates"
            );
            assert!(
                back.iter().zip(&x).all(|(a, b)| a.to_bits() == b.to_bits()),
                "FINDING: fmi2GetContinuousStates gave {back:?} after fmi2SetContinuousStates({x:?})"
            );
        }
    }

    fn get_vector(&mut self, b: &mut Bytes, i: usize, which: Vector) {
        let nx = self.nx(b, i);
        let expected = if which == Vector::EventIndicators {
            0
        } else {
            nx
        };
        let n = self.length(b, expected);
        let pass_null = n > 0 && b.u8() % 32 == 0;
        let mut v = vec![f64::NAN; n];
        let p = if pass_null {
            null_mut()
        } else {
            v.as_mut_ptr()
        };
        let c = self.component(i);
        let (what, s) = match which {
            Vector::States => ("fmi2GetContinuousStates", fmi2GetContinuousStates(c, p, n)),
            Vector::Nominals => (
                "fmi2GetNominalsOfContinuousStates",
                fmi2GetNominalsOfContinuousStates(c, p, n),
            ),
            Vector::Derivatives => ("fmi2GetDerivatives", fmi2GetDerivatives(c, p, n)),
            Vector::EventIndicators => ("fmi2GetEventIndicators", fmi2GetEventIndicators(c, p, n)),
        };
        self.check(i, what, s);
        if self.trace && s == OK {
            eprintln!("  {what} = {v:?}");
        }
        if n != expected || pass_null {
            assert_eq!(
                s, ERROR,
                "FINDING: {what} with length {n} (the model has {expected}, NULL {pass_null}) returned {s}"
            );
        }
        if s == OK {
            let vrs: &[u32] = match which {
                Vector::Derivatives => self.slots[i]
                    .as_ref()
                    .map_or(&[], |s| s.interface.derivatives),
                _ => self.slots[i].as_ref().map_or(&[], |s| s.interface.states),
            };
            assert_finite(what, vrs, &v);
            if which == Vector::Nominals {
                assert!(
                    v.iter().all(|x| *x > 0.0),
                    "FINDING: {what} = {v:?}, a nominal <= 0"
                );
            }
        }
    }

    fn new_discrete_states(&mut self, b: &mut Bytes, i: usize) -> Option<Fmi2EventInfo> {
        let mut info = Fmi2EventInfo {
            new_discrete_states_needed: 7,
            terminate_simulation: 7,
            nominals_of_continuous_states_changed: 7,
            values_of_continuous_states_changed: 7,
            next_event_time_defined: 7,
            next_event_time: f64::NAN,
        };
        let pass_null = b.u8() % 32 == 0;
        let p = if pass_null { null_mut() } else { &mut info };
        let s = fmi2NewDiscreteStates(self.component(i), p);
        self.check(i, "fmi2NewDiscreteStates", s);
        if pass_null {
            assert_eq!(
                s, ERROR,
                "FINDING: fmi2NewDiscreteStates(NULL) returned {s}"
            );
        }
        if s != OK {
            return None;
        }
        for v in [
            info.new_discrete_states_needed,
            info.terminate_simulation,
            info.nominals_of_continuous_states_changed,
            info.values_of_continuous_states_changed,
            info.next_event_time_defined,
        ] {
            assert!(
                v == 0 || v == 1,
                "FINDING: fmi2NewDiscreteStates returned fmi2OK and the fmi2Boolean {v}: {info:?}"
            );
        }
        if info.next_event_time_defined == 1 {
            assert!(
                info.next_event_time.is_finite(),
                "FINDING: fmi2NewDiscreteStates: nextEventTime = {}",
                info.next_event_time
            );
        }
        Some(info)
    }

    /// Returns enterEventMode after fmi2OK.
    fn completed_integrator_step(&mut self, b: &mut Bytes, i: usize) -> Option<bool> {
        let no_prior = b.u8() as c_int % 3;
        let (mut enter, mut terminate) = (7 as c_int, 7 as c_int);
        let null_kind = if b.u8() % 32 == 0 { 1 + b.below(2) } else { 0 };
        let pe = if null_kind == 1 {
            null_mut()
        } else {
            &mut enter
        };
        let pt = if null_kind == 2 {
            null_mut()
        } else {
            &mut terminate
        };
        let s = fmi2CompletedIntegratorStep(self.component(i), no_prior, pe, pt);
        self.check(i, "fmi2CompletedIntegratorStep", s);
        if null_kind != 0 {
            assert_eq!(
                s, ERROR,
                "FINDING: fmi2CompletedIntegratorStep with a NULL output returned {s}"
            );
        }
        if s != OK {
            return None;
        }
        assert!(
            (enter == 0 || enter == 1) && (terminate == 0 || terminate == 1),
            "FINDING: fmi2CompletedIntegratorStep returned fmi2OK and enterEventMode = {enter}, terminateSimulation = {terminate}"
        );
        Some(enter == 1)
    }

    /// The event iteration of an ME master: fmi2EnterEventMode, fmi2NewDiscreteStates until no
    /// new discrete states are needed (at most 4 times), fmi2EnterContinuousTimeMode.
    fn event_iteration(&mut self, b: &mut Bytes, i: usize) {
        if b.u8() % 4 != 0 {
            self.simple(i, "fmi2EnterEventMode", fmi2EnterEventMode);
        }
        for _ in 0..4 {
            match self.new_discrete_states(b, i) {
                Some(info) if info.new_discrete_states_needed == 1 => continue,
                _ => break,
            }
        }
        self.simple(
            i,
            "fmi2EnterContinuousTimeMode",
            fmi2EnterContinuousTimeMode,
        );
    }

    /// A typical ME master step (explicit Euler): x and dx at t, fmi2SetTime(t + h),
    /// fmi2SetContinuousStates(x + h dx), fmi2CompletedIntegratorStep, an event iteration if
    /// asked for, then fmi2GetReal of some variables.
    fn me_step(&mut self, b: &mut Bytes, i: usize) {
        let nx = self.nx(b, i);
        let time = self.slots[i].as_ref().map_or(0.0, |s| s.time);
        let h = match b.u8() % 16 {
            0..=9 => 1e-3,
            10 | 11 => 1e-2,
            12 => 0.1,
            13 => 1e-6,
            _ => b.real(1e-3),
        };
        let c = self.component(i);
        let mut dx = vec![f64::NAN; nx];
        let s = fmi2GetDerivatives(c, dx.as_mut_ptr(), nx);
        self.check(i, "fmi2GetDerivatives", s);
        let dx_ok = s == OK;
        if dx_ok {
            let vrs = self.slots[i]
                .as_ref()
                .map_or(&[][..], |s| s.interface.derivatives);
            assert_finite("fmi2GetDerivatives", vrs, &dx);
        }
        let mut x = vec![f64::NAN; nx];
        let s = fmi2GetContinuousStates(c, x.as_mut_ptr(), nx);
        self.check(i, "fmi2GetContinuousStates", s);
        let x_ok = s == OK;
        if x_ok {
            let vrs = self.slots[i]
                .as_ref()
                .map_or(&[][..], |s| s.interface.states);
            assert_finite("fmi2GetContinuousStates", vrs, &x);
        }
        let t = time + h;
        if self.trace {
            eprintln!("  ME step t = {time:e} + h = {h:e}, x = {x:?}, dx = {dx:?}");
        }
        let s = fmi2SetTime(c, t);
        self.check(i, "fmi2SetTime", s);
        if s == OK {
            assert!(t.is_finite(), "FINDING: fmi2SetTime({t}) returned fmi2OK");
            if let Some(slot) = self.slots[i].as_mut() {
                slot.time = t;
            }
        }
        if x_ok {
            let next: Vec<f64> = if dx_ok {
                x.iter()
                    .zip(&dx)
                    .map(|(x, d)| self.steer(x + h * d))
                    .collect()
            } else {
                x
            };
            let s = fmi2SetContinuousStates(c, next.as_ptr(), nx);
            self.check(i, "fmi2SetContinuousStates", s);
            if s == OK {
                assert!(
                    next.iter().all(|v| v.is_finite()),
                    "FINDING: fmi2SetContinuousStates({next:?}) returned fmi2OK"
                );
            }
        }
        if self.completed_integrator_step(b, i) == Some(true) {
            self.event_iteration(b, i);
        }
        self.get_real(b, i);
    }

    /// SetupExperiment, EnterInitializationMode, ExitInitializationMode (and for ME the event
    /// iteration that leads to Continuous-Time Mode): a short way into the stepping states.
    fn initialize(&mut self, b: &mut Bytes, i: usize) {
        let start = [0.0, 1.0, -5.0, 1e6][b.below(4)];
        let tol_def = b.bool() as c_int;
        let s = fmi2SetupExperiment(self.component(i), tol_def, 1e-6, start, 0, 0.0);
        self.check(i, "fmi2SetupExperiment", s);
        if s == OK {
            if let Some(slot) = self.slots[i].as_mut() {
                slot.time = start;
            }
        }
        self.simple(
            i,
            "fmi2EnterInitializationMode",
            fmi2EnterInitializationMode,
        );
        if b.u8() % 4 == 0 {
            self.set_real(b, i);
        }
        self.simple(i, "fmi2ExitInitializationMode", fmi2ExitInitializationMode);
        let me = self.slots[i].as_ref().is_some_and(|s| s.kind == ME);
        if me && self.new_discrete_states(b, i).is_some() {
            self.simple(
                i,
                "fmi2EnterContinuousTimeMode",
                fmi2EnterContinuousTimeMode,
            );
        }
    }

    fn status(&mut self, b: &mut Bytes, i: usize) {
        let c = self.component(i);
        let kind = match b.u8() % 4 {
            0 => b.u32() as c_int,
            k => k as c_int - 1,
        };
        let null_out = b.u8() % 8 == 0;
        let (what, s) = match b.u8() % 5 {
            0 => {
                let mut v = 0;
                (
                    "fmi2GetStatus",
                    fmi2GetStatus(c, kind, if null_out { null_mut() } else { &mut v }),
                )
            }
            1 => {
                let mut v = f64::NAN;
                let s = fmi2GetRealStatus(c, kind, if null_out { null_mut() } else { &mut v });
                if s == OK {
                    assert!(
                        v.is_finite(),
                        "FINDING: fmi2GetRealStatus({kind}) = {v} with fmi2OK"
                    );
                }
                ("fmi2GetRealStatus", s)
            }
            2 => {
                let mut v = 0;
                (
                    "fmi2GetIntegerStatus",
                    fmi2GetIntegerStatus(c, kind, if null_out { null_mut() } else { &mut v }),
                )
            }
            3 => {
                let mut v = 0;
                (
                    "fmi2GetBooleanStatus",
                    fmi2GetBooleanStatus(c, kind, if null_out { null_mut() } else { &mut v }),
                )
            }
            _ => {
                let mut v = null();
                (
                    "fmi2GetStringStatus",
                    fmi2GetStringStatus(c, kind, if null_out { null_mut() } else { &mut v }),
                )
            }
        };
        self.check(i, what, s);
    }
}

/// Runs one fuzz input. Panics (a finding) when an assertion above fails.
pub fn run(data: &[u8]) {
    run_with(data, false)
}

/// As `run`, printing every operation and status to stderr (for minimising a reproducer).
pub fn run_with(data: &[u8], trace: bool) {
    run_full(data, trace, MASK_KNOWN_FINDINGS)
}

/// As `run_with`; `mask = false` also makes the calls of the known findings.
pub fn run_full(data: &[u8], trace: bool, mask: bool) {
    let mut b = Bytes::new(data);
    let mut w = World {
        slots: (0..MAX_INSTANCES).map(|_| None).collect(),
        stale: Vec::new(),
        blobs: Vec::new(),
        big_steps: 0,
        trace,
        mask,
    };
    let mut ops = 0;
    while !b.done() && ops < MAX_OPS {
        w.one(&mut b);
        ops += 1;
    }
    // Free FMU states of some instances explicitly, leave the rest to fmi2FreeInstance.
    for i in 0..MAX_INSTANCES {
        if let Some(slot) = w.slots[i].as_mut() {
            if slot.states.len() % 2 == 1 {
                for mut h in std::mem::take(&mut slot.states) {
                    let s = fmi2FreeFMUstate(slot.c, &mut h);
                    assert!(
                        (0..=3).contains(&s),
                        "fmi2FreeFMUstate at the end returned {s}"
                    );
                }
            }
        }
    }
    w.after_op();
    w.slots.clear(); // fmi2FreeInstance for each live instance
}
