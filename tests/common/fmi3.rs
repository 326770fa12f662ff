//! Calls the exported FMI 3.0 functions in-process, the way an importer does, with a logger that
//! records what the FMU says. Included by `#[path]` from the FMI 3.0 tests.
#![allow(dead_code, clippy::not_unsafe_ptr_arg_deref)]

pub use flexarm_fmu::fmi3::exports as x;
use flexarm_fmu::fmi3::interface::Fmi3Interface;
use libc::{c_char, c_int, c_void};
use std::ffi::{CStr, CString};
use std::ptr::{null, null_mut};
use std::sync::Mutex;

pub const OK: c_int = 0;
pub const WARNING: c_int = 1;
pub const DISCARD: c_int = 2;
pub const ERROR: c_int = 3;
pub const FATAL: c_int = 4;

/// What the FMU logged: (status, category, message).
#[derive(Default)]
pub struct Log3(pub Mutex<Vec<(i32, String, String)>>);

pub extern "C" fn record(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    // SAFETY: env is the Log3 of the instance (it outlives it); the strings are the FMU's.
    let log = unsafe { &*(env as *const Log3) };
    let text = |p: *const c_char| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned();
    log.0
        .lock()
        .unwrap()
        .push((status, text(category), text(message)));
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Iface {
    ME,
    CS,
    /// Co-Simulation with eventModeUsed.
    CSEvent,
}

pub struct Fmu3 {
    pub c: *mut c_void,
    pub log: Box<Log3>,
    pub iface: &'static Fmi3Interface,
    pub kind: Iface,
}

unsafe impl Send for Fmu3 {}

impl Fmu3 {
    pub fn new(iface: &'static Fmi3Interface, kind: Iface) -> Fmu3 {
        Self::try_new(iface, kind, iface.instantiation_token, "test").expect("instantiated")
    }

    pub fn try_new(
        iface: &'static Fmi3Interface,
        kind: Iface,
        token: &str,
        name: &str,
    ) -> Option<Fmu3> {
        Self::try_new_with_update(iface, kind, token, name, None)
    }

    /// Co-Simulation (`kind` CS or CSEvent) may take an intermediate update callback.
    pub fn try_new_with_update(
        iface: &'static Fmi3Interface,
        kind: Iface,
        token: &str,
        name: &str,
        update: Option<x::IntermediateUpdateFn>,
    ) -> Option<Fmu3> {
        let log: Box<Log3> = Box::default();
        let env = &*log as *const Log3 as *mut c_void;
        let name = CString::new(name).unwrap();
        let token = CString::new(token).unwrap();
        // SAFETY: valid strings; the log outlives the instance (dropped after it).
        let c = unsafe {
            match kind {
                Iface::ME => x::fmi3InstantiateModelExchange(
                    name.as_ptr(),
                    token.as_ptr(),
                    null(),
                    0,
                    1,
                    env,
                    Some(record),
                ),
                Iface::CS | Iface::CSEvent => x::fmi3InstantiateCoSimulation(
                    name.as_ptr(),
                    token.as_ptr(),
                    null(),
                    0,
                    1,
                    (kind == Iface::CSEvent) as u8,
                    0,
                    null(),
                    0,
                    env,
                    Some(record),
                    update,
                ),
            }
        };
        (!c.is_null()).then_some(Fmu3 {
            c,
            log,
            iface,
            kind,
        })
    }

    /// What the FMU said, without the logCalls trace.
    pub fn messages(&self) -> Vec<String> {
        let log = self.log.0.lock().unwrap();
        log.iter()
            .filter(|e| e.1 != "logCalls")
            .map(|e| e.2.clone())
            .collect()
    }

    pub fn last(&self) -> String {
        self.messages().last().cloned().unwrap_or_default()
    }

    pub fn vr(&self, name: &str) -> u32 {
        self.iface
            .by_name(name)
            .unwrap_or_else(|| panic!("{name}"))
            .vr
    }

    pub fn set_n_modes(&self, n: u64) -> c_int {
        unsafe {
            let s = x::fmi3EnterConfigurationMode(self.c);
            if s != OK {
                return s;
            }
            let s = x::fmi3SetUInt64(self.c, &self.iface.n_modes_vr, 1, &n, 1);
            if s != OK {
                return s;
            }
            x::fmi3ExitConfigurationMode(self.c)
        }
    }

    pub fn enter_init(&self) -> c_int {
        unsafe { x::fmi3EnterInitializationMode(self.c, 0, 0.0, 0.0, 0, 0.0) }
    }

    /// Through initialization into Event Mode (ME, CS with event mode) or Step Mode.
    pub fn initialize(&self) {
        assert_eq!(self.enter_init(), OK, "{:?}", self.messages());
        assert_eq!(
            unsafe { x::fmi3ExitInitializationMode(self.c) },
            OK,
            "{:?}",
            self.messages()
        );
    }

    pub fn get(&self, name: &str) -> Vec<f64> {
        let vr = self.vr(name);
        let n = self.size(name);
        let mut out = vec![f64::NAN; n];
        let s = unsafe { x::fmi3GetFloat64(self.c, &vr, 1, out.as_mut_ptr(), n) };
        assert_eq!(s, OK, "get {name}: {:?}", self.messages());
        out
    }

    pub fn n_modes(&self) -> usize {
        let mut n = 0u64;
        let s = unsafe { x::fmi3GetUInt64(self.c, &self.iface.n_modes_vr, 1, &mut n, 1) };
        assert_eq!(s, OK);
        n as usize
    }

    pub fn size(&self, name: &str) -> usize {
        match self.iface.by_name(name).unwrap().pattern {
            Some(_) => self.n_modes(),
            None => 1,
        }
    }

    pub fn set(&self, name: &str, values: &[f64]) -> c_int {
        let vr = self.vr(name);
        unsafe { x::fmi3SetFloat64(self.c, &vr, 1, values.as_ptr(), values.len()) }
    }

    pub fn step(&self, tc: f64, h: f64) -> c_int {
        let (mut a, mut b, mut c) = (0u8, 0u8, 0u8);
        let mut last = 0.0;
        unsafe { x::fmi3DoStep(self.c, tc, h, 0, &mut a, &mut b, &mut c, &mut last) }
    }

    /// fmi3GetVariableDependencies' rows for `vr`, asked with the count
    /// fmi3GetNumberOfVariableDependencies gives: (element of the dependent, independent, its
    /// element, kind).
    pub fn dependencies(&self, vr: u32) -> Vec<(usize, u32, usize, c_int)> {
        let mut count = 0;
        let s = unsafe { x::fmi3GetNumberOfVariableDependencies(self.c, vr, &mut count) };
        assert_eq!(s, OK, "{:?}", self.messages());
        let (mut de, mut ind, mut ie, mut kind) = (
            vec![0; count],
            vec![0; count],
            vec![0; count],
            vec![0; count],
        );
        let s = unsafe {
            x::fmi3GetVariableDependencies(
                self.c,
                vr,
                de.as_mut_ptr(),
                ind.as_mut_ptr(),
                ie.as_mut_ptr(),
                kind.as_mut_ptr(),
                count,
            )
        };
        assert_eq!(s, OK, "{:?}", self.messages());
        (0..count)
            .map(|i| (de[i], ind[i], ie[i], kind[i]))
            .collect()
    }

    pub fn number_of_states(&self) -> usize {
        let mut n = usize::MAX;
        assert_eq!(
            unsafe { x::fmi3GetNumberOfContinuousStates(self.c, &mut n) },
            OK
        );
        n
    }

    pub fn free(mut self) {
        unsafe { x::fmi3FreeInstance(self.c) };
        self.c = null_mut();
    }
}

impl Drop for Fmu3 {
    fn drop(&mut self) {
        if !self.c.is_null() {
            unsafe { x::fmi3FreeInstance(self.c) };
        }
    }
}
