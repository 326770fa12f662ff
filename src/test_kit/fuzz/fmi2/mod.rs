//! The FMI 2.0 fuzz harness, shared by the libFuzzer target (fuzz/fuzz_targets/fmi2_calls.rs)
//! and the stable replay test (tests/fuzz_replay.rs). By group of calls: `lifecycle`, `values`
//! (get/set), `cs`, `me`, `fmu_state`, `derivatives`, and `logger` (the logger's checks).
//!
//! `run(data)` decodes the bytes into a sequence of FMI 2.0 calls on up to three instances of
//! the FMUs, Model Exchange and Co-Simulation, and makes them through the exported C functions
//! (by the safe wrappers of the test kit, `crate::test_kit::fmi2`), in-process, the way an
//! importer would. Every pointer passed keeps the C contract (arrays are at least `n` long or
//! NULL, components are live ones or NULL); everything else — call order, interface (ME calls on CS instances and the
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
//! - the logger (the test kit's `Recorder`) always gets the instance's componentEnvironment,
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

mod cs;
mod derivatives;
mod fmu_state;
mod lifecycle;
mod logger;
mod me;
mod values;

use super::bytes::Bytes;
use super::Harness;
use crate::interface::{
    arm_controller, flexible_arm, BaseType, Causality, Interface, ARM_CONTROLLER_MODES,
    FLEXIBLE_ARM_MODES,
};
use crate::test_kit::fmi2::*;
use libc::{c_char, c_int, c_void};
use logger::{callbacks, drain};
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
}

impl Harness for World {
    const FREE_STATE: (super::FreeState, &'static str) = (fmi2FreeFMUstate, "fmi2FreeFMUstate");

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

    fn live(&mut self) -> impl Iterator<Item = (*mut c_void, &mut Vec<*mut c_void>)> {
        self.slots
            .iter_mut()
            .flatten()
            .map(|s| (s.c, &mut s.states))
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
    let w = World {
        slots: (0..MAX_INSTANCES).map(|_| None).collect(),
        stale: Vec::new(),
        blobs: Vec::new(),
        big_steps: 0,
        trace,
        mask,
    };
    super::run_input(w, data, MAX_OPS);
}
