//! The FMI 3.0 fuzz harness, shared by the libFuzzer target (fuzz/fuzz_targets/fmi3_calls.rs)
//! and the stable replay test (tests/fuzz_replay.rs).
//!
//! `run(data)` decodes the bytes into a sequence of FMI 3.0 calls on up to three instances of
//! both FMUs, Model Exchange, Co-Simulation (with and without event mode) and the refused
//! Scheduled Execution, and makes them through the exported C functions (by the safe wrappers of
//! the test kit, `crate::test_kit::fmi3::x`), in-process, the way an importer would. Every
//! pointer passed keeps the C contract (arrays are at least as long as the lengths given, or
//! NULL; instances are live ones or NULL); everything else — call order, interface, the
//! structural parameter n_modes in and out of Configuration Mode, value references, value
//! counts (arrays are sized by n_modes), values, times, vector lengths, derivative seeds,
//! dependency queries, FMU state handles (live, freed, of another instance), serialized bytes —
//! is the fuzzer's.
//!
//! It asserts (a failed assertion is a finding, reported as a panic / crash):
//! - every returned status is in 0..=4 and none is fmi3Fatal;
//! - no panic escapes an exported function (under libFuzzer the panic hook aborts even on a
//!   panic the FMU would catch, so a caught panic is a finding too);
//! - every Float64 read after fmi3OK is finite (fmi3GetFloat64, fmi3GetContinuousStates,
//!   fmi3GetContinuousStateDerivatives, fmi3GetNominalsOfContinuousStates (also > 0),
//!   fmi3GetEventIndicators, and fmi3GetDirectionalDerivative / fmi3GetAdjointDerivative for
//!   seeds within +-1e6), and fmi3DoStep's lastSuccessfulTime after fmi3OK is tc + h;
//! - fmi3DoStep's fmi3Discard: a step refused at a hard validity limit (terminateSimulation)
//!   leaves the FMU at its time (tc, within the FMU's tolerance), lastSuccessfulTime that time;
//!   any other stops within the step at lastSuccessfulTime; earlyReturn is never set;
//! - fmi3GetNumberOfContinuousStates after fmi3OK is 2 + 2 n_modes for the plant and 0 for the
//!   controller; fmi3SetContinuousStates with a non-finite value is not fmi3OK, and after fmi3OK
//!   fmi3GetContinuousStates gives back what was set; every fmi3Boolean output is 0 or 1;
//! - fmi3Instantiate* returns NULL for a NULL or empty instance name, a NULL or unknown
//!   instantiation token, required intermediate variables or Scheduled Execution, and an
//!   instance otherwise;
//! - the logger (the kit's `Log3`) always gets the instance's instanceEnvironment, non-NULL
//!   strings and a status in 0..=4 (its `violations()` and `Log3::stray_calls()` stay empty).
//!
//! Work per input is bounded (MAX_OPS operations, MAX_BIG_STEPS expensive steps or
//! initializations) so that an input's run time stays well below libFuzzer's timeout.
//!
//! Encoding: each operation is an op byte (% OPS, see `World::one`), a slot byte
//! (% MAX_INSTANCES), then the op's own bytes; fuzz/seeds/make_fmi3_seeds.py writes hand-made
//! seeds in it.

#![allow(
    dead_code,
    clippy::manual_is_multiple_of,
    clippy::manual_range_patterns
)]

mod cs;
mod derivatives;
mod fmu_state;
mod lifecycle;
mod me;
mod values;

use super::bytes::Bytes;
use super::Harness;
use crate::fmi3::interface::{Fmi3Interface, ALL};
use crate::test_kit::fmi3::{x, Log3, DISCARD, FATAL, OK};
use libc::{c_int, c_void};
use std::ptr::null_mut;

pub const MAX_OPS: usize = 160;
/// Operations per input that may cost many integrator steps or a large design (fmi3DoStep with
/// h > 0.5 s or a tolerance below 1e-9, initialization with n_modes > 4).
pub const MAX_BIG_STEPS: usize = 2;
pub const MAX_INSTANCES: usize = 3;
/// Number of operations the op byte selects from.
pub const OPS: u8 = 40;
/// Vector lengths the harness passes at most (arrays are allocated that long).
const MAX_VECTOR: usize = 40;

/// The interface an instance was made for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    ME,
    CS,
    /// Co-Simulation with eventModeUsed.
    CSEvent,
}

struct Slot {
    c: x::Fmi3Instance,
    iface: &'static Fmi3Interface,
    kind: Kind,
    log: Box<Log3>,
    /// Live FMU states of this instance.
    states: Vec<x::Fmi3FMUState>,
    /// The instance's time as far as the harness knows (tc for fmi3DoStep, fmi3SetTime).
    time: f64,
}

impl Slot {
    fn plant(&self) -> bool {
        self.iface.model_identifier == "FlexibleArm"
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        // The FMU must release every FMU state it still holds (a sanitizer checks for leaks).
        x::fmi3FreeInstance(self.c);
    }
}

struct World {
    slots: Vec<Option<Slot>>,
    /// Handles freed by fmi3FreeFMUState or made by instances since freed; passing one is a
    /// stale handle (the FMU looks handles up, it never dereferences them).
    stale: Vec<x::Fmi3FMUState>,
    /// Serialized states of any instance and model.
    blobs: Vec<Vec<u8>>,
    big_steps: usize,
    trace: bool,
}

fn assert_finite(what: &str, values: &[f64]) {
    for (k, v) in values.iter().enumerate() {
        assert!(
            v.is_finite(),
            "FINDING: {what} returned fmi3OK with value {k} = {v}"
        );
    }
}

/// Values decoded for the first n places, then `fill` up to MAX_VECTOR (the buffers passed are
/// that long).
fn padded(mut values: Vec<f64>, fill: f64) -> Vec<f64> {
    values.resize(MAX_VECTOR.max(values.len()), fill);
    values
}

fn assert_flag(what: &str, b: u8) {
    assert!(b <= 1, "FINDING: {what} wrote the fmi3Boolean {b}");
}

impl World {
    fn component(&self, i: usize) -> x::Fmi3Instance {
        self.slots[i].as_ref().map_or(null_mut(), |s| s.c)
    }

    /// The instance's description, or for an empty slot either (taking one byte).
    fn iface_of(&self, b: &mut Bytes, i: usize) -> &'static Fmi3Interface {
        match &self.slots[i] {
            Some(slot) => slot.iface,
            None => ALL[b.below(2)],
        }
    }

    fn check(&self, i: usize, what: &str, s: c_int) -> c_int {
        if self.trace {
            eprintln!("  {what} -> {s}");
        }
        assert!(
            (0..=4).contains(&s),
            "{what} returned status {s}, outside 0..=4"
        );
        if s == FATAL {
            let last = self.slots[i]
                .as_ref()
                .and_then(|s| s.log.entries().last().map(|e| e.2.clone()))
                .unwrap_or_default();
            panic!("FINDING: {what} returned fmi3Fatal; last log message: {last:?}");
        }
        s
    }

    fn simple(&mut self, i: usize, what: &str, f: fn(x::Fmi3Instance) -> c_int) -> c_int {
        let s = f(self.component(i));
        self.check(i, what, s)
    }

    /// The instance's n_modes, read through fmi3GetUInt64 (None where that is refused).
    fn n_modes(&self, i: usize) -> Option<usize> {
        let slot = self.slots[i].as_ref()?;
        let mut n = 0u64;
        let s = x::fmi3GetUInt64(slot.c, &slot.iface.n_modes_vr, 1, &mut n, 1);
        (s == OK).then_some(n as usize)
    }

    /// The number of continuous states the instance has now, by its n_modes.
    fn nx(&self, i: usize) -> usize {
        match &self.slots[i] {
            Some(slot) if slot.plant() => 2 + 2 * self.n_modes(i).unwrap_or(0),
            _ => 0,
        }
    }

    /// A vector length: mostly the right one, sometimes off by one, zero or anything.
    fn length(&self, b: &mut Bytes, expected: usize) -> usize {
        match b.u8() % 8 {
            0 => 0,
            1 => expected + 1,
            2 => expected.saturating_sub(1),
            3 => b.below(MAX_VECTOR + 1),
            _ => expected,
        }
        .min(MAX_VECTOR)
    }
}

impl Harness for World {
    const FREE_STATE: (super::FreeState, &'static str) = (x::fmi3FreeFMUState, "fmi3FreeFMUState");

    fn one(&mut self, b: &mut Bytes) {
        let op = b.u8() % OPS;
        let i = b.below(MAX_INSTANCES);
        if self.trace {
            eprintln!("op {op} on slot {i}");
        }
        match op {
            0 | 1 => self.instantiate(b, i),
            2 => self.free_instance(i),
            3 => {
                self.simple(
                    i,
                    "fmi3EnterConfigurationMode",
                    x::fmi3EnterConfigurationMode,
                );
            }
            4 | 5 => self.set_n_modes(b, i),
            6 => {
                self.simple(i, "fmi3ExitConfigurationMode", x::fmi3ExitConfigurationMode);
            }
            7 => self.enter_initialization(b, i),
            8 => {
                self.simple(
                    i,
                    "fmi3ExitInitializationMode",
                    x::fmi3ExitInitializationMode,
                );
            }
            9 => self.initialize(b, i),
            10 => {
                self.simple(i, "fmi3Terminate", x::fmi3Terminate);
            }
            11 => {
                self.simple(i, "fmi3Reset", x::fmi3Reset);
            }
            12 => self.debug_logging(b, i),
            13 | 14 => self.get_float64(b, i),
            15 | 16 => self.set_float64(b, i),
            17 => self.int32_boolean(b, i),
            18 => self.other_types(b, i),
            19 | 20 => self.do_step(b, i),
            21 => self.step_mode_and_output_derivatives(b, i),
            22 => self.update_discrete_states(b, i),
            23 => {
                self.simple(i, "fmi3EnterEventMode", x::fmi3EnterEventMode);
            }
            24 => {
                self.simple(
                    i,
                    "fmi3EnterContinuousTimeMode",
                    x::fmi3EnterContinuousTimeMode,
                );
            }
            25 => self.set_time(b, i),
            26 => self.set_continuous_states(b, i),
            27 => self.get_vector(b, i),
            28 => self.completed_integrator_step(b, i),
            29 | 30 => self.me_step(b, i),
            31 => self.counts(i),
            32 | 33 => self.derivative(b, i),
            34 => self.dependencies(b, i),
            35 => self.get_state(b, i),
            36 => self.set_or_free_state(b, i),
            37 => self.serialize(b, i),
            38 => self.deserialize(b, i),
            39 => {
                let v = crate::test_kit::fmi2::fmu_string(x::fmi3GetVersion());
                assert_eq!(v.as_deref(), Some(&b"3.0"[..]));
            }
            _ => unreachable!("op {op} >= OPS"),
        }
        self.after_op();
    }

    /// After every operation: the logger's contract held for every instance.
    fn after_op(&mut self) {
        for slot in self.slots.iter().flatten() {
            let violations = slot.log.violations();
            assert!(
                violations.is_empty(),
                "FINDING: the logger was called against its contract: {violations:?}"
            );
            if self.trace {
                for e in slot.log.entries() {
                    eprintln!("  [log {} {}] {}", e.0, e.1, e.2);
                }
            }
            slot.log.clear();
        }
        assert_eq!(
            Log3::stray_calls(),
            0,
            "FINDING: the logger got a NULL or foreign instanceEnvironment"
        );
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
    let w = World {
        slots: (0..MAX_INSTANCES).map(|_| None).collect(),
        stale: Vec::new(),
        blobs: Vec::new(),
        big_steps: 0,
        trace,
    };
    super::run_input(w, data, MAX_OPS);
}
