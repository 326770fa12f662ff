//! The FMI 3.0 side of the test kit: `Fmu3`, an instance made through the exported functions
//! in-process, the way an importer does, with a logger that records what the FMU says. The
//! exports themselves are `x`.
#![allow(clippy::not_unsafe_ptr_arg_deref)]

use crate::fmi3::interface::Fmi3Interface;
use crate::test_kit::recorder::{Entry, Journal};
pub use crate::test_kit::{DISCARD, ERROR, FATAL, OK, WARNING};
use libc::{c_char, c_int, c_void};
use std::ffi::{CStr, CString};
use std::ptr::{null, null_mut};
use std::sync::atomic::AtomicUsize;

/// Safe-signature wrappers of every fmi3* export, with the same names. Each forwards to the
/// `unsafe extern "C"` export: the callers keep the standard's pointer rules (a live instance or
/// NULL, arrays as long as the lengths given), which is what the exports' safety conditions ask.
#[allow(non_snake_case, clippy::too_many_arguments)]
pub mod x {
    use crate::fmi3::exports as e;
    pub use crate::fmi3::exports::{
        Fmi3Boolean, Fmi3FMUState, Fmi3Instance, Fmi3Status, Fmi3String, Fmi3ValueReference,
        IntermediateUpdateFn, LogMessageFn,
    };
    use libc::{c_int, c_void, size_t};

    macro_rules! safe {
        ($($name:ident($($arg:ident: $ty:ty),*) -> $ret:ty;)*) => {
            $(
                pub fn $name($($arg: $ty),*) -> $ret {
                    // SAFETY: forwarded as given; see the module comment.
                    unsafe { e::$name($($arg),*) }
                }
            )*
        };
    }

    /// The test-only hook: the instance's next call panics inside the FMU.
    #[cfg(feature = "test-hooks")]
    pub fn flexarm_fmi3_test_panic_on_next_call(c: Fmi3Instance) {
        // SAFETY: as above.
        unsafe { e::flexarm_fmi3_test_panic_on_next_call(c) }
    }

    safe! {
    fmi3GetVersion() -> Fmi3String;
    fmi3InstantiateModelExchange(instance_name: Fmi3String, instantiation_token: Fmi3String, resource_path: Fmi3String, visible: Fmi3Boolean, logging_on: Fmi3Boolean, instance_environment: *mut c_void, log_message: Option<LogMessageFn>) -> Fmi3Instance;
    fmi3InstantiateCoSimulation(instance_name: Fmi3String, instantiation_token: Fmi3String, resource_path: Fmi3String, visible: Fmi3Boolean, logging_on: Fmi3Boolean, event_mode_used: Fmi3Boolean, early_return_allowed: Fmi3Boolean, required_intermediate_variables: *const Fmi3ValueReference, n_required_intermediate_variables: size_t, instance_environment: *mut c_void, log_message: Option<LogMessageFn>, intermediate_update: Option<IntermediateUpdateFn>) -> Fmi3Instance;
    fmi3InstantiateScheduledExecution(instance_name: Fmi3String, instantiation_token: Fmi3String, resource_path: Fmi3String, visible: Fmi3Boolean, logging_on: Fmi3Boolean, instance_environment: *mut c_void, log_message: Option<LogMessageFn>, clock_update: Option<unsafe extern "C" fn(*mut c_void)>, lock_preemption: Option<unsafe extern "C" fn()>, unlock_preemption: Option<unsafe extern "C" fn()>) -> Fmi3Instance;
    fmi3FreeInstance(c: Fmi3Instance) -> ();
    fmi3SetDebugLogging(c: Fmi3Instance, logging_on: Fmi3Boolean, n: size_t, categories: *const Fmi3String) -> Fmi3Status;
    fmi3EnterConfigurationMode(c: Fmi3Instance) -> Fmi3Status;
    fmi3ExitConfigurationMode(c: Fmi3Instance) -> Fmi3Status;
    fmi3EnterInitializationMode(c: Fmi3Instance, tolerance_defined: Fmi3Boolean, tolerance: f64, start_time: f64, stop_time_defined: Fmi3Boolean, stop_time: f64) -> Fmi3Status;
    fmi3ExitInitializationMode(c: Fmi3Instance) -> Fmi3Status;
    fmi3EnterEventMode(c: Fmi3Instance) -> Fmi3Status;
    fmi3Terminate(c: Fmi3Instance) -> Fmi3Status;
    fmi3Reset(c: Fmi3Instance) -> Fmi3Status;
    fmi3GetFloat64(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *mut f64, n: size_t) -> Fmi3Status;
    fmi3SetFloat64(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *const f64, n: size_t) -> Fmi3Status;
    fmi3GetInt32(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *mut i32, n: size_t) -> Fmi3Status;
    fmi3SetInt32(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *const i32, n: size_t) -> Fmi3Status;
    fmi3GetUInt64(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *mut u64, n: size_t) -> Fmi3Status;
    fmi3SetUInt64(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *const u64, n: size_t) -> Fmi3Status;
    fmi3GetBoolean(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *mut Fmi3Boolean, n: size_t) -> Fmi3Status;
    fmi3SetBoolean(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *const Fmi3Boolean, n: size_t) -> Fmi3Status;
    fmi3GetBinary(c: Fmi3Instance, vrs: *const u32, nvr: size_t, sizes: *mut size_t, values: *mut *const u8, n: size_t) -> Fmi3Status;
    fmi3SetBinary(c: Fmi3Instance, vrs: *const u32, nvr: size_t, sizes: *const size_t, values: *const *const u8, n: size_t) -> Fmi3Status;
    fmi3GetNumberOfVariableDependencies(c: Fmi3Instance, dependent: u32, n: *mut size_t) -> Fmi3Status;
    fmi3GetVariableDependencies(c: Fmi3Instance, dependent: u32, element_indices_of_dependent: *mut size_t, independents: *mut u32, element_indices_of_independents: *mut size_t, dependency_kinds: *mut c_int, n: size_t) -> Fmi3Status;
    fmi3GetFMUState(c: Fmi3Instance, state: *mut Fmi3FMUState) -> Fmi3Status;
    fmi3SetFMUState(c: Fmi3Instance, state: Fmi3FMUState) -> Fmi3Status;
    fmi3FreeFMUState(c: Fmi3Instance, state: *mut Fmi3FMUState) -> Fmi3Status;
    fmi3SerializedFMUStateSize(c: Fmi3Instance, state: Fmi3FMUState, size: *mut size_t) -> Fmi3Status;
    fmi3SerializeFMUState(c: Fmi3Instance, state: Fmi3FMUState, out: *mut u8, size: size_t) -> Fmi3Status;
    fmi3DeserializeFMUState(c: Fmi3Instance, bytes: *const u8, size: size_t, state: *mut Fmi3FMUState) -> Fmi3Status;
    fmi3GetDirectionalDerivative(c: Fmi3Instance, unknowns: *const u32, nu: size_t, knowns: *const u32, nk: size_t, seed: *const f64, ns: size_t, sensitivity: *mut f64, nsens: size_t) -> Fmi3Status;
    fmi3GetAdjointDerivative(c: Fmi3Instance, unknowns: *const u32, nu: size_t, knowns: *const u32, nk: size_t, seed: *const f64, ns: size_t, sensitivity: *mut f64, nsens: size_t) -> Fmi3Status;
    fmi3UpdateDiscreteStates(c: Fmi3Instance, discrete_states_need_update: *mut Fmi3Boolean, terminate_simulation: *mut Fmi3Boolean, nominals_changed: *mut Fmi3Boolean, values_changed: *mut Fmi3Boolean, next_event_time_defined: *mut Fmi3Boolean, next_event_time: *mut f64) -> Fmi3Status;
    fmi3EnterContinuousTimeMode(c: Fmi3Instance) -> Fmi3Status;
    fmi3CompletedIntegratorStep(c: Fmi3Instance, no_set_fmu_state_prior_to_current_point: Fmi3Boolean, enter_event_mode: *mut Fmi3Boolean, terminate_simulation: *mut Fmi3Boolean) -> Fmi3Status;
    fmi3SetTime(c: Fmi3Instance, time: f64) -> Fmi3Status;
    fmi3SetContinuousStates(c: Fmi3Instance, x: *const f64, n: size_t) -> Fmi3Status;
    fmi3GetContinuousStateDerivatives(c: Fmi3Instance, out: *mut f64, n: size_t) -> Fmi3Status;
    fmi3GetEventIndicators(c: Fmi3Instance, out: *mut f64, n: size_t) -> Fmi3Status;
    fmi3GetContinuousStates(c: Fmi3Instance, out: *mut f64, n: size_t) -> Fmi3Status;
    fmi3GetNominalsOfContinuousStates(c: Fmi3Instance, out: *mut f64, n: size_t) -> Fmi3Status;
    fmi3GetNumberOfEventIndicators(c: Fmi3Instance, n: *mut size_t) -> Fmi3Status;
    fmi3GetNumberOfContinuousStates(c: Fmi3Instance, n: *mut size_t) -> Fmi3Status;
    fmi3EnterStepMode(c: Fmi3Instance) -> Fmi3Status;
    fmi3GetOutputDerivatives(c: Fmi3Instance, vrs: *const u32, nvr: size_t, orders: *const i32, values: *mut f64, n: size_t) -> Fmi3Status;
    fmi3DoStep(c: Fmi3Instance, current_communication_point: f64, communication_step_size: f64, no_set_fmu_state_prior_to_current_point: Fmi3Boolean, event_handling_needed: *mut Fmi3Boolean, terminate_simulation: *mut Fmi3Boolean, early_return: *mut Fmi3Boolean, last_successful_time: *mut f64) -> Fmi3Status;
    fmi3GetFloat32(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *mut f32, n: size_t) -> Fmi3Status;
    fmi3SetFloat32(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *const f32, n: size_t) -> Fmi3Status;
    fmi3GetInt8(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *mut i8, n: size_t) -> Fmi3Status;
    fmi3SetInt8(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *const i8, n: size_t) -> Fmi3Status;
    fmi3GetUInt8(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *mut u8, n: size_t) -> Fmi3Status;
    fmi3SetUInt8(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *const u8, n: size_t) -> Fmi3Status;
    fmi3GetInt16(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *mut i16, n: size_t) -> Fmi3Status;
    fmi3SetInt16(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *const i16, n: size_t) -> Fmi3Status;
    fmi3GetUInt16(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *mut u16, n: size_t) -> Fmi3Status;
    fmi3SetUInt16(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *const u16, n: size_t) -> Fmi3Status;
    fmi3GetUInt32(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *mut u32, n: size_t) -> Fmi3Status;
    fmi3SetUInt32(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *const u32, n: size_t) -> Fmi3Status;
    fmi3GetInt64(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *mut i64, n: size_t) -> Fmi3Status;
    fmi3SetInt64(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *const i64, n: size_t) -> Fmi3Status;
    fmi3GetString(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *mut Fmi3String, n: size_t) -> Fmi3Status;
    fmi3SetString(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *const Fmi3String, n: size_t) -> Fmi3Status;
    fmi3GetClock(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *mut Fmi3Boolean) -> Fmi3Status;
    fmi3SetClock(c: Fmi3Instance, vrs: *const u32, nvr: size_t, values: *const Fmi3Boolean) -> Fmi3Status;
    fmi3GetIntervalDecimal(c: Fmi3Instance, vrs: *const u32, nvr: size_t, intervals: *mut f64, qualifiers: *mut c_int) -> Fmi3Status;
    fmi3GetIntervalFraction(c: Fmi3Instance, vrs: *const u32, nvr: size_t, counters: *mut u64, resolutions: *mut u64, qualifiers: *mut c_int) -> Fmi3Status;
    fmi3GetShiftDecimal(c: Fmi3Instance, vrs: *const u32, nvr: size_t, shifts: *mut f64) -> Fmi3Status;
    fmi3GetShiftFraction(c: Fmi3Instance, vrs: *const u32, nvr: size_t, counters: *mut u64, resolutions: *mut u64) -> Fmi3Status;
    fmi3SetIntervalDecimal(c: Fmi3Instance, vrs: *const u32, nvr: size_t, intervals: *const f64) -> Fmi3Status;
    fmi3SetIntervalFraction(c: Fmi3Instance, vrs: *const u32, nvr: size_t, counters: *const u64, resolutions: *const u64) -> Fmi3Status;
    fmi3SetShiftDecimal(c: Fmi3Instance, vrs: *const u32, nvr: size_t, shifts: *const f64) -> Fmi3Status;
    fmi3SetShiftFraction(c: Fmi3Instance, vrs: *const u32, nvr: size_t, counters: *const u64, resolutions: *const u64) -> Fmi3Status;
    fmi3EvaluateDiscreteStates(c: Fmi3Instance) -> Fmi3Status;
    fmi3ActivateModelPartition(c: Fmi3Instance, clock: u32, activation_time: f64) -> Fmi3Status;
    }
}

/// What the FMU logged: (status, category, message), and the breaches of the logger's contract
/// (a NULL string, a status outside 0..=4) in `violations()`. A call whose environment is NULL
/// or not a Log3 cannot be recorded anywhere; it is counted in `stray_calls()`.
pub type Log3 = Journal<(i32, String, String)>;

impl Entry for (i32, String, String) {
    const MAGIC: u64 = 0x464c_4558_4152_4d33;
    fn stray() -> &'static AtomicUsize {
        static STRAY_CALLS: AtomicUsize = AtomicUsize::new(0);
        &STRAY_CALLS
    }
}

/// The fmi3LogMessageCallback writing into the Log3 that is its instanceEnvironment.
pub extern "C" fn record(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    // SAFETY: the environment is the Log3 of the instance, which outlives it.
    let Some(log) = (unsafe { Log3::of(env) }) else {
        return;
    };
    let mut broken = Vec::new();
    if !(0..=4).contains(&status) {
        broken.push(format!("status {status} outside 0..=4"));
    }
    let mut text = |what: &str, p: *const c_char| {
        if p.is_null() {
            broken.push(format!("{what} is NULL"));
            return String::new();
        }
        // SAFETY: the FMU passes NUL-terminated strings that live through the call.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    };
    let entry = (status, text("category", category), text("message", message));
    broken.into_iter().for_each(|b| log.violation(b));
    log.push(entry);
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
        let env = log.environment();
        let name = CString::new(name).unwrap();
        let token = CString::new(token).unwrap();
        // The log outlives the instance (dropped after it).
        let c = match kind {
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
        let log = self.log.entries();
        log.into_iter()
            .filter(|e| e.1 != "logCalls")
            .map(|e| e.2)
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
        {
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
        x::fmi3EnterInitializationMode(self.c, 0, 0.0, 0.0, 0, 0.0)
    }

    /// Through initialization into Event Mode (ME, CS with event mode) or Step Mode.
    pub fn initialize(&self) {
        assert_eq!(self.enter_init(), OK, "{:?}", self.messages());
        assert_eq!(
            x::fmi3ExitInitializationMode(self.c),
            OK,
            "{:?}",
            self.messages()
        );
    }

    pub fn get(&self, name: &str) -> Vec<f64> {
        let vr = self.vr(name);
        let n = self.size(name);
        let mut out = vec![f64::NAN; n];
        let s = x::fmi3GetFloat64(self.c, &vr, 1, out.as_mut_ptr(), n);
        assert_eq!(s, OK, "get {name}: {:?}", self.messages());
        out
    }

    pub fn n_modes(&self) -> usize {
        let mut n = 0u64;
        let s = x::fmi3GetUInt64(self.c, &self.iface.n_modes_vr, 1, &mut n, 1);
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
        x::fmi3SetFloat64(self.c, &vr, 1, values.as_ptr(), values.len())
    }

    pub fn step(&self, tc: f64, h: f64) -> c_int {
        let (mut a, mut b, mut c) = (0u8, 0u8, 0u8);
        let mut last = 0.0;
        x::fmi3DoStep(self.c, tc, h, 0, &mut a, &mut b, &mut c, &mut last)
    }

    /// fmi3GetVariableDependencies' rows for `vr`, asked with the count
    /// fmi3GetNumberOfVariableDependencies gives: (element of the dependent, independent, its
    /// element, kind).
    pub fn dependencies(&self, vr: u32) -> Vec<(usize, u32, usize, c_int)> {
        let mut count = 0;
        let s = x::fmi3GetNumberOfVariableDependencies(self.c, vr, &mut count);
        assert_eq!(s, OK, "{:?}", self.messages());
        let (mut de, mut ind, mut ie, mut kind) = (
            vec![0; count],
            vec![0; count],
            vec![0; count],
            vec![0; count],
        );
        let s = x::fmi3GetVariableDependencies(
            self.c,
            vr,
            de.as_mut_ptr(),
            ind.as_mut_ptr(),
            ie.as_mut_ptr(),
            kind.as_mut_ptr(),
            count,
        );
        assert_eq!(s, OK, "{:?}", self.messages());
        (0..count)
            .map(|i| (de[i], ind[i], ie[i], kind[i]))
            .collect()
    }

    pub fn number_of_states(&self) -> usize {
        let mut n = usize::MAX;
        assert_eq!(x::fmi3GetNumberOfContinuousStates(self.c, &mut n), OK);
        n
    }

    pub fn free(mut self) {
        x::fmi3FreeInstance(self.c);
        self.c = null_mut();
    }
}

impl Drop for Fmu3 {
    fn drop(&mut self) {
        if !self.c.is_null() {
            x::fmi3FreeInstance(self.c);
        }
    }
}
