//! Safe-signature wrappers of the exported FMI functions, with the same names, for the in-process
//! tests, benchmarks, examples and fuzzing (included by `#[path]`). Each forwards to the
//! `unsafe extern "C"` export: the callers keep the standard's pointer rules (valid component,
//! arrays as long as the lengths given), which is what the exports' safety conditions ask.
#![allow(
    dead_code,
    non_snake_case,
    clippy::not_unsafe_ptr_arg_deref,
    clippy::too_many_arguments
)]

use flexarm_fmu::fmi2::exports as x;
#[allow(unused_imports)]
pub use flexarm_fmu::fmi2::exports::recorder::{LogEntry, Recorder};
pub use flexarm_fmu::fmi2::exports::Fmi2EventInfo;
#[allow(unused_imports)]
pub use flexarm_fmu::fmi2::exports::{
    CallbackFunctions, Fmi2Boolean, Fmi2Component, Fmi2Status, Fmi2String, LoggerFn,
};
use libc::{c_char, c_int, c_void, size_t};

macro_rules! safe {
    ($($name:ident($($arg:ident: $ty:ty),*) -> $ret:ty;)*) => {
        $(
            pub fn $name($($arg: $ty),*) -> $ret {
                // SAFETY: forwarded as given; see the module comment.
                unsafe { x::$name($($arg),*) }
            }
        )*
    };
}

#[cfg(feature = "test-hooks")]
pub fn flexarm_test_panic_on_next_call(c: Fmi2Component) {
    // SAFETY: as above.
    unsafe { x::flexarm_test_panic_on_next_call(c) }
}

safe! {
    fmi2GetTypesPlatform() -> Fmi2String;
    fmi2GetVersion() -> Fmi2String;
    fmi2Instantiate(instance_name: Fmi2String, fmu_type: c_int, guid: Fmi2String, resource_location: Fmi2String, functions: *const CallbackFunctions, visible: Fmi2Boolean, logging_on: Fmi2Boolean) -> Fmi2Component;
    fmi2FreeInstance(c: Fmi2Component) -> ();
    fmi2SetDebugLogging(c: Fmi2Component, logging_on: Fmi2Boolean, n: size_t, categories: *const Fmi2String) -> Fmi2Status;
    fmi2SetupExperiment(c: Fmi2Component, tolerance_defined: Fmi2Boolean, tolerance: f64, start_time: f64, stop_time_defined: Fmi2Boolean, stop_time: f64) -> Fmi2Status;
    fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status;
    fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status;
    fmi2Terminate(c: Fmi2Component) -> Fmi2Status;
    fmi2Reset(c: Fmi2Component) -> Fmi2Status;
    fmi2GetReal(c: Fmi2Component, vr: *const u32, n: size_t, value: *mut f64) -> Fmi2Status;
    fmi2GetInteger(c: Fmi2Component, vr: *const u32, n: size_t, value: *mut c_int) -> Fmi2Status;
    fmi2GetBoolean(c: Fmi2Component, vr: *const u32, n: size_t, value: *mut Fmi2Boolean) -> Fmi2Status;
    fmi2GetString(c: Fmi2Component, vr: *const u32, n: size_t, value: *mut Fmi2String) -> Fmi2Status;
    fmi2SetReal(c: Fmi2Component, vr: *const u32, n: size_t, value: *const f64) -> Fmi2Status;
    fmi2SetInteger(c: Fmi2Component, vr: *const u32, n: size_t, value: *const c_int) -> Fmi2Status;
    fmi2SetBoolean(c: Fmi2Component, vr: *const u32, n: size_t, value: *const Fmi2Boolean) -> Fmi2Status;
    fmi2SetString(c: Fmi2Component, vr: *const u32, n: size_t, value: *const Fmi2String) -> Fmi2Status;
    fmi2GetFMUstate(c: Fmi2Component, state: *mut *mut c_void) -> Fmi2Status;
    fmi2SetFMUstate(c: Fmi2Component, state: *mut c_void) -> Fmi2Status;
    fmi2FreeFMUstate(c: Fmi2Component, state: *mut *mut c_void) -> Fmi2Status;
    fmi2SerializedFMUstateSize(c: Fmi2Component, state: *mut c_void, size: *mut size_t) -> Fmi2Status;
    fmi2SerializeFMUstate(c: Fmi2Component, state: *mut c_void, out: *mut c_char, size: size_t) -> Fmi2Status;
    fmi2DeSerializeFMUstate(c: Fmi2Component, bytes: *const c_char, size: size_t, state: *mut *mut c_void) -> Fmi2Status;
    fmi2GetDirectionalDerivative(c: Fmi2Component, unknown: *const u32, n_unknown: size_t, known: *const u32, n_known: size_t, dv_known: *const f64, dv_unknown: *mut f64) -> Fmi2Status;
    fmi2EnterEventMode(c: Fmi2Component) -> Fmi2Status;
    fmi2NewDiscreteStates(c: Fmi2Component, info: *mut Fmi2EventInfo) -> Fmi2Status;
    fmi2EnterContinuousTimeMode(c: Fmi2Component) -> Fmi2Status;
    fmi2CompletedIntegratorStep(c: Fmi2Component, no_set_prior: Fmi2Boolean, enter_event_mode: *mut Fmi2Boolean, terminate_simulation: *mut Fmi2Boolean) -> Fmi2Status;
    fmi2SetTime(c: Fmi2Component, time: f64) -> Fmi2Status;
    fmi2SetContinuousStates(c: Fmi2Component, x: *const f64, nx: size_t) -> Fmi2Status;
    fmi2GetContinuousStates(c: Fmi2Component, x: *mut f64, nx: size_t) -> Fmi2Status;
    fmi2GetNominalsOfContinuousStates(c: Fmi2Component, x_nominal: *mut f64, nx: size_t) -> Fmi2Status;
    fmi2GetDerivatives(c: Fmi2Component, derivatives: *mut f64, nx: size_t) -> Fmi2Status;
    fmi2GetEventIndicators(c: Fmi2Component, indicators: *mut f64, ni: size_t) -> Fmi2Status;
    fmi2SetRealInputDerivatives(c: Fmi2Component, vr: *const u32, n: size_t, order: *const c_int, value: *const f64) -> Fmi2Status;
    fmi2GetRealOutputDerivatives(c: Fmi2Component, vr: *const u32, n: size_t, order: *const c_int, value: *mut f64) -> Fmi2Status;
    fmi2DoStep(c: Fmi2Component, tc: f64, h: f64, no_set_prior: Fmi2Boolean) -> Fmi2Status;
    fmi2CancelStep(c: Fmi2Component) -> Fmi2Status;
    fmi2GetStatus(c: Fmi2Component, kind: c_int, value: *mut Fmi2Status) -> Fmi2Status;
    fmi2GetRealStatus(c: Fmi2Component, kind: c_int, value: *mut f64) -> Fmi2Status;
    fmi2GetIntegerStatus(c: Fmi2Component, kind: c_int, value: *mut c_int) -> Fmi2Status;
    fmi2GetBooleanStatus(c: Fmi2Component, kind: c_int, value: *mut Fmi2Boolean) -> Fmi2Status;
    fmi2GetStringStatus(c: Fmi2Component, kind: c_int, value: *mut Fmi2String) -> Fmi2Status;
}
