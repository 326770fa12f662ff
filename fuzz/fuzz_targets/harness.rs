//! The fuzz harness, shared by the libFuzzer target (fuzz/fuzz_targets/fmi2_calls.rs) and the
//! stable replay test (tests/fuzz_replay.rs, which includes this file with `#[path]`).
//!
//! `run(data)` decodes the bytes into a sequence of FMI 2.0 calls on up to three instances of
//! the FMUs and makes them through the exported C functions, in-process, the way an importer
//! would. Every pointer passed keeps the C contract (arrays are at least `n` long, components
//! are live ones or NULL); everything else — call order, value references, values, times,
//! state handles (including freed and foreign ones), serialized bytes — is the fuzzer's.
//!
//! It asserts (a failed assertion is a finding, reported as a panic / crash):
//! - every returned status is in 0..=4 and none is fmi2Fatal (the only sanctioned fmi2Fatal is
//!   the FMU's test-only panic hook, which this harness never triggers);
//! - no panic escapes an exported function (under libFuzzer the panic hook aborts even on a
//!   panic the FMU would catch, so a caught panic is a finding too);
//! - every Real read after fmi2OK (fmi2GetReal, fmi2GetRealStatus) is finite;
//! - fmi2Instantiate returns NULL exactly for the refused argument combinations;
//! - unmodified serialized bytes deserialize with fmi2OK; the logger always gets the
//!   instance's componentEnvironment and NUL-terminated strings.
//!
//! Work per input is bounded (MAX_OPS calls, MAX_BIG_STEPS expensive fmi2DoStep calls) so that
//! an input's run time stays well below libFuzzer's timeout.

#![allow(
    dead_code,
    clippy::missing_safety_doc,
    clippy::manual_is_multiple_of,
    clippy::manual_range_patterns
)]

use flexarm_fmu::fmi2::exports::*;
use flexarm_fmu::interface::{arm_controller, flexible_arm, BaseType, Causality, Interface};
use libc::{c_char, c_int, c_void};
use std::ffi::{CStr, CString};
use std::ptr::{null, null_mut};

pub const MAX_OPS: usize = 160;
/// fmi2DoStep calls allowed per input whose step may take many internal integrator steps
/// (h > 0.5 s, or a tolerance below 1e-9). The integrator caps one call at 10^6 steps.
pub const MAX_BIG_STEPS: usize = 2;
pub const MAX_INSTANCES: usize = 3;

/// Known findings that the harness steers around while they are open, so that fuzzing can look
/// for new ones; each gets a reproducer in the corpus. None is open: finding 1 (fmi2DoStep with
/// tc + h overflowing to +inf, after which fmi2LastSuccessfulTime was +inf with fmi2OK) is fixed,
/// and its reproducer, fuzz/corpus/fmi2_calls/finding1-doStep-tc-plus-h-overflows, is replayed
/// by tests/fuzz_replay.rs.
pub const MASK_KNOWN_FINDINGS: bool = false;

const OK: c_int = 0;
const FATAL: c_int = 4;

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
// The recording logger.

/// What the logger saw for one instance: its componentEnvironment points here.
pub struct Log {
    magic: u64,
    pub messages: usize,
    pub last: String,
    trace: bool,
}

const LOG_MAGIC: u64 = 0x464c_4558_4152_4d21;

/// The FMU formats every message as ("%s", message), so a non-variadic function taking the
/// one string argument receives it (x86-64 System V passes it in the same register either way).
extern "C" fn record(
    env: *mut c_void,
    name: *const c_char,
    status: c_int,
    category: *const c_char,
    fmt: *const c_char,
    message: *const c_char,
) {
    assert!(!env.is_null(), "the logger got a NULL componentEnvironment");
    let log = unsafe { &mut *(env as *mut Log) };
    assert_eq!(
        log.magic, LOG_MAGIC,
        "the logger got a foreign componentEnvironment"
    );
    assert!((0..=4).contains(&status), "logged status {status}");
    for p in [name, category, fmt, message] {
        assert!(!p.is_null(), "the logger got a NULL string");
    }
    let fmt = unsafe { CStr::from_ptr(fmt) };
    assert_eq!(
        fmt.to_bytes(),
        b"%s",
        "the message must be passed as (\"%s\", message)"
    );
    log.messages += 1;
    log.last = unsafe { CStr::from_ptr(message) }
        .to_string_lossy()
        .into_owned();
    if log.trace {
        eprintln!("  [log {status}] {}", log.last);
    }
}

fn callbacks(log: *mut Log, with_logger: bool) -> Box<CallbackFunctions> {
    let logger: LoggerFn =
        unsafe { std::mem::transmute(record as extern "C" fn(_, _, _, _, _, _)) };
    Box::new(CallbackFunctions {
        logger: with_logger.then_some(logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: log as *mut c_void,
    })
}

// ---------------------------------------------------------------------------------------------
// The harness state.

struct Slot {
    c: *mut c_void,
    interface: &'static Interface,
    log: Box<Log>,
    _callbacks: Box<CallbackFunctions>,
    /// Live FMU states of this instance.
    states: Vec<*mut c_void>,
    /// The instance's time as far as the harness knows (valid tc for fmi2DoStep).
    time: f64,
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

const INTERFACES: [&Interface; 2] = [&flexible_arm::INTERFACE, &arm_controller::INTERFACE];

fn check_status(w: &World, slot: Option<&Slot>, what: &str, s: c_int) -> c_int {
    if w.trace {
        eprintln!("  -> {s}");
    }
    assert!(
        (0..=4).contains(&s),
        "{what} returned status {s}, outside 0..=4"
    );
    let last = slot.map(|s| s.log.last.as_str()).unwrap_or("");
    assert_ne!(
        s, FATAL,
        "FINDING: {what} returned fmi2Fatal; last log message: {last:?}"
    );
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
        let op = b.u8() % 32;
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
            27 | 28 => self.unsupported(b, i),
            29 => self.status(b, i),
            30 => {
                assert_eq!(
                    unsafe { CStr::from_ptr(fmi2GetVersion()) }.to_bytes(),
                    b"2.0"
                );
                assert_eq!(
                    unsafe { CStr::from_ptr(fmi2GetTypesPlatform()) }.to_bytes(),
                    b"default"
                );
            }
            _ => {
                // A typical master step: set an input, step, read every output.
                self.set_real(b, i);
                self.do_step(b, i);
                self.get_real(b, i);
            }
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
        let interface = INTERFACES[(which & 1) as usize];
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
            0 => 0,
            1 => 2,
            2 => -1,
            _ => 1,
        };
        let resource_kind = b.u8() % 4;
        let resource = match resource_kind {
            0 => None,
            1 => Some(CString::new("").unwrap()),
            _ => Some(CString::new("file:///tmp/flexarm-fuzz/resources").unwrap()),
        };
        let callbacks_kind = b.u8() % 16;
        let logging_on = b.u8() as c_int % 3;
        let visible = b.u8() as c_int % 2;

        let mut log = Box::new(Log {
            magic: LOG_MAGIC,
            messages: 0,
            last: String::new(),
            trace: self.trace,
        });
        let cb = callbacks(&mut *log, callbacks_kind != 1);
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
        let must_work = which <= 11
            && name_kind >= 3
            && fmu_type == 1
            && callbacks_kind > 1
            && resource_kind >= 2;
        let must_fail = which > 11 || name_kind <= 1 || fmu_type != 1 || callbacks_kind <= 1;
        if must_fail {
            assert!(c.is_null(), "FINDING: fmi2Instantiate accepted a refused argument combination (guid kind {which}, name kind {name_kind}, fmuType {fmu_type}, callbacks kind {callbacks_kind})");
            if callbacks_kind > 1 {
                assert!(
                    log.messages > 0,
                    "fmi2Instantiate refused without a logged reason"
                );
            }
        }
        if must_work {
            assert!(
                !c.is_null(),
                "fmi2Instantiate refused a valid instance: {:?}",
                log.last
            );
        }
        if c.is_null() {
            return;
        }
        // The instance name is copied: the FMU must not keep our CString.
        drop(name);
        drop(guid);
        drop(resource);
        self.slots[i] = Some(Slot {
            c,
            interface,
            log,
            _callbacks: cb,
            states: Vec::new(),
            time: 0.0,
        });
    }

    fn interface_of(&self, b: &mut Bytes, i: usize) -> &'static Interface {
        self.slots[i]
            .as_ref()
            .map_or(INTERFACES[b.below(2)], |s| s.interface)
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
        if self.mask && tc.is_finite() && h.is_finite() && !(tc + h).is_finite() {
            h = 1e-3; // known finding 1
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
            let last = self.slots[i].as_ref().map(|s| s.log.last.clone());
            for (vr, v) in vrs.iter().zip(&values) {
                assert!(
                    v.is_finite(),
                    "FINDING: fmi2GetReal returned fmi2OK with vr {vr} = {v} (last log {last:?})"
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
                        let sum = flexarm_fmu::snapshot::checksum(&bytes[..body]);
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

    fn unsupported(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let vrs = self.vrs(b, interface);
        let n = vrs.len();
        let orders = vec![1 as c_int; n];
        let values = vec![0.5f64; n];
        let mut out = vec![0.0f64; n];
        let c = self.component(i);
        let (what, s) = match b.u8() % 4 {
            0 => (
                "fmi2GetDirectionalDerivative",
                fmi2GetDirectionalDerivative(
                    c,
                    vrs.as_ptr(),
                    n,
                    vrs.as_ptr(),
                    n,
                    values.as_ptr(),
                    out.as_mut_ptr(),
                ),
            ),
            1 => (
                "fmi2SetRealInputDerivatives",
                fmi2SetRealInputDerivatives(c, vrs.as_ptr(), n, orders.as_ptr(), values.as_ptr()),
            ),
            2 => (
                "fmi2GetRealOutputDerivatives",
                fmi2GetRealOutputDerivatives(c, vrs.as_ptr(), n, orders.as_ptr(), out.as_mut_ptr()),
            ),
            _ => ("fmi2CancelStep", fmi2CancelStep(c)),
        };
        self.check(i, what, s);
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
    w.slots.clear(); // fmi2FreeInstance for each live instance
}
