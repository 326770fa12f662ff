//! Calls the exported FMI functions in-process, the way an importer does, with a logger that
//! records what the FMU says.
#![allow(dead_code)]

use flexarm_fmu::fmi2::exports::*;
use libc::{c_char, c_int, c_void};
use std::ffi::{CStr, CString};
use std::sync::Mutex;

pub const OK: c_int = 0;
pub const DISCARD: c_int = 2;
pub const ERROR: c_int = 3;
pub const FATAL: c_int = 4;

/// What the logger received: (status, category, message, instance name).
pub type Log = Mutex<Vec<(c_int, String, String, String)>>;

/// The FMU formats every message as ("%s", message), so a non-variadic function taking the one
/// string argument receives it (x86-64 System V passes it in the same register either way).
extern "C" fn record(
    env: *mut c_void,
    name: *const c_char,
    status: c_int,
    category: *const c_char,
    _fmt: *const c_char,
    message: *const c_char,
) {
    let log = unsafe { &*(env as *const Log) };
    let text = |p: *const c_char| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned();
    log.lock()
        .unwrap()
        .push((status, text(category), text(message), text(name)));
}

pub struct Fmu {
    pub c: *mut c_void,
    pub log: Box<Log>,
    _callbacks: Box<CallbackFunctions>,
}

// The tests move instances to threads; each is used by one thread at a time.
unsafe impl Send for Fmu {}

pub fn callbacks(log: &Log) -> Box<CallbackFunctions> {
    let logger: LoggerFn =
        unsafe { std::mem::transmute(record as extern "C" fn(_, _, _, _, _, _)) };
    Box::new(CallbackFunctions {
        logger: Some(logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: log as *const Log as *mut c_void,
    })
}

impl Fmu {
    pub fn instantiate(guid: &str) -> Option<Fmu> {
        Self::instantiate_with("test", 1, guid)
    }

    pub fn instantiate_with(name: &str, fmu_type: c_int, guid: &str) -> Option<Fmu> {
        let log: Box<Log> = Box::default();
        let cb = callbacks(&log);
        let name = CString::new(name).unwrap();
        let guid = CString::new(guid).unwrap();
        let c = fmi2Instantiate(
            name.as_ptr(),
            fmu_type,
            guid.as_ptr(),
            c"file:///tmp".as_ptr(),
            &*cb,
            0,
            0,
        );
        (!c.is_null()).then_some(Fmu {
            c,
            log,
            _callbacks: cb,
        })
    }

    pub fn messages(&self) -> Vec<String> {
        self.log
            .lock()
            .unwrap()
            .iter()
            .map(|(_, _, m, _)| m.clone())
            .collect()
    }

    pub fn last_message(&self) -> String {
        self.messages().last().cloned().unwrap_or_default()
    }

    pub fn setup(&self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> c_int {
        fmi2SetupExperiment(
            self.c,
            tolerance.is_some() as c_int,
            tolerance.unwrap_or(0.0),
            start,
            stop.is_some() as c_int,
            stop.unwrap_or(0.0),
        )
    }

    pub fn initialize(&self) {
        assert_eq!(self.setup(None, 0.0, None), OK);
        assert_eq!(fmi2EnterInitializationMode(self.c), OK);
        assert_eq!(
            fmi2ExitInitializationMode(self.c),
            OK,
            "{:?}",
            self.messages()
        );
    }

    pub fn set_real(&self, vr: u32, v: f64) -> c_int {
        fmi2SetReal(self.c, &vr, 1, &v)
    }

    pub fn get_real(&self, vr: u32) -> f64 {
        let mut v = f64::NAN;
        assert_eq!(
            fmi2GetReal(self.c, &vr, 1, &mut v),
            OK,
            "{:?}",
            self.messages()
        );
        v
    }

    pub fn reals(&self, vrs: &[u32]) -> Vec<f64> {
        let mut out = vec![0.0; vrs.len()];
        assert_eq!(
            fmi2GetReal(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()),
            OK,
            "{:?}",
            self.messages()
        );
        out
    }

    pub fn set_integer(&self, vr: u32, v: c_int) -> c_int {
        fmi2SetInteger(self.c, &vr, 1, &v)
    }

    pub fn step(&self, t: f64, h: f64) -> c_int {
        fmi2DoStep(self.c, t, h, 1)
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        fmi2FreeInstance(self.c);
    }
}
