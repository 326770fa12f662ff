//! A logger that records what the FMI 2.0 FMUs say, for Rust programs that drive them in-process
//! through the exported functions: this crate's tests, benchmarks, fuzzing and examples.
//!
//! It is not variadic (stable Rust cannot define a C-variadic function), and needs not be: the
//! FMUs of this library pass each message as the format itself, '%' doubled, with no variable
//! arguments (see `CLogger::call` in `fmi2::exports`), and the fixed arguments of a variadic call are passed as in a
//! plain one on every C calling convention. It reads only such messages.
//!
//! It also checks the logger's contract and records each breach in `violations()` (a harness
//! asserts that list empty): a NULL string, a status outside 0..=4, a format with a printf
//! directive other than "%%". A call whose environment is NULL or not a Recorder cannot be
//! recorded anywhere; it is counted in `stray_calls()`.

use crate::fmi2::exports::{CallbackFunctions, Fmi2Status, Fmi2String, LoggerFn};
use libc::c_void;
use std::ffi::CStr;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard};

/// One call of the logger.
#[derive(Debug, Clone, PartialEq)]
pub struct LogEntry {
    pub status: i32,
    pub category: String,
    pub message: String,
    pub instance: String,
}

/// What a recording logger keeps: the entries it was given and the breaches of the logger's
/// contract. The FMI 2.0 `Recorder` and the FMI 3.0 `Log3` are this for their entry types; a
/// mark tells a live one from a foreign environment. The locks are taken through poisoning: a
/// test that panicked while logging still leaves a readable record.
#[derive(Debug)]
pub struct Journal<E> {
    magic: u64,
    entries: Mutex<Vec<E>>,
    violations: Mutex<Vec<String>>,
}

/// The type of a journal's entries: the mark of a live journal of them, and the count of the
/// logger calls whose environment was NULL or not a live journal of them.
pub trait Entry: Clone {
    const MAGIC: u64;
    fn stray() -> &'static AtomicUsize;
}

/// The FMI 2.0 recorder.
pub type Recorder = Journal<LogEntry>;

impl Entry for LogEntry {
    const MAGIC: u64 = 0x464c_4558_4152_4d21;
    fn stray() -> &'static AtomicUsize {
        static STRAY_CALLS: AtomicUsize = AtomicUsize::new(0);
        &STRAY_CALLS
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl<E: Entry> Default for Journal<E> {
    fn default() -> Self {
        Journal {
            magic: E::MAGIC,
            entries: Mutex::default(),
            violations: Mutex::default(),
        }
    }
}

impl<E: Entry> Journal<E> {
    /// The environment pointer that makes the logger write here. The journal must outlive
    /// every instance made with it (the environment stays valid: FMI 2.0 2.1.5, FMI 3.0 2.3.1).
    pub fn environment(&self) -> *mut c_void {
        self as *const Self as *mut c_void
    }

    /// The journal a logger's environment points to; None (counted in `stray_calls`) if it is
    /// NULL or not a live journal of these entries.
    ///
    /// # Safety
    /// `env` is NULL or points to memory readable for a `Journal`: the environment an FMU
    /// passes back is the journal it was given, which outlives the instance; the mark only
    /// catches an FMU that passes some other pointer.
    pub(crate) unsafe fn of<'a>(env: *mut c_void) -> Option<&'a Self> {
        // SAFETY: as the caller promises.
        let journal = unsafe { (env as *const Self).as_ref() }.filter(|j| j.magic == E::MAGIC);
        if journal.is_none() {
            E::stray().fetch_add(1, Ordering::Relaxed);
        }
        journal
    }

    pub fn entries(&self) -> Vec<E> {
        lock(&self.entries).clone()
    }

    pub fn len(&self) -> usize {
        lock(&self.entries).len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Clears the entries (not the violations).
    pub fn clear(&self) {
        lock(&self.entries).clear();
    }

    /// The breaches of the logger's contract seen so far.
    pub fn violations(&self) -> Vec<String> {
        lock(&self.violations).clone()
    }

    /// Logger calls, process-wide, whose environment was NULL or not a live journal of these
    /// entries.
    pub fn stray_calls() -> usize {
        E::stray().load(Ordering::Relaxed)
    }

    pub(crate) fn push(&self, entry: E) {
        lock(&self.entries).push(entry);
    }

    pub(crate) fn violation(&self, what: String) {
        lock(&self.violations).push(what);
    }
}

impl Recorder {
    /// Callbacks whose logger writes into this recorder. The recorder must outlive every
    /// instance made with them (FMI 2.0 2.1.5: the environment stays valid).
    pub fn callbacks(&self) -> CallbackFunctions {
        type Record = extern "C" fn(*mut c_void, Fmi2String, Fmi2Status, Fmi2String, Fmi2String);
        CallbackFunctions {
            // SAFETY: the FMUs call the logger with the five fixed arguments only (above), which
            // the non-variadic function receives unchanged.
            logger: Some(unsafe { std::mem::transmute::<Record, LoggerFn>(record) }),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: self.environment(),
        }
    }
}

/// The first printf directive of a format other than "%%", if any.
fn directive(format: &[u8]) -> Option<String> {
    let mut i = 0;
    while i < format.len() {
        if format[i] == b'%' {
            if format.get(i + 1) != Some(&b'%') {
                let end = (i + 2).min(format.len());
                return Some(String::from_utf8_lossy(&format[i..end]).into_owned());
            }
            i += 1;
        }
        i += 1;
    }
    None
}

extern "C" fn record(
    env: *mut c_void,
    instance: Fmi2String,
    status: Fmi2Status,
    category: Fmi2String,
    format: Fmi2String,
) {
    let text = |p: Fmi2String| {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: the FMU passes NUL-terminated strings that live through the call.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    // SAFETY: the environment is the Recorder that made these callbacks, still alive.
    let Some(recorder) = (unsafe { Recorder::of(env) }) else {
        return;
    };
    if !(0..=4).contains(&status) {
        recorder.violation(format!("status {status} outside 0..=4"));
    }
    for (what, p) in [
        ("instanceName", instance),
        ("category", category),
        ("message", format),
    ] {
        if p.is_null() {
            recorder.violation(format!("{what} is NULL"));
        }
    }
    if !format.is_null() {
        // SAFETY: as in `text`.
        let bytes = unsafe { CStr::from_ptr(format) }.to_bytes();
        if let Some(d) = directive(bytes) {
            recorder.violation(format!(
                "the format has the directive {d:?}: {}",
                String::from_utf8_lossy(bytes)
            ));
        }
    }
    let entry = LogEntry {
        status,
        category: text(category),
        message: text(format).replace("%%", "%"),
        instance: text(instance),
    };
    recorder.push(entry);
}
