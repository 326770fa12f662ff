//! The FMI 3.0 C boundary: every function of fmi3Functions.h, written from the standard's
//! signatures (fmi3FunctionTypes.h, fmi3PlatformTypes.h). The only `unsafe` of the FMI 3.0
//! layer is here: it turns the importer's pointers into Rust references and slices after
//! checking them, catches every panic (returned as fmi3Fatal), and hands the call to the safe
//! `Instance`.
//!
//! Every exported function is `unsafe extern "C"`: its safety conditions are the standard's: an
//! instance that fmi3Instantiate... returned and fmi3FreeInstance has not released, and arrays
//! and pointers valid for the lengths given.

#![allow(non_snake_case, clippy::missing_safety_doc, clippy::too_many_arguments)]

// The pointer checks of the FMI 2.0 boundary (a C string, an array of n elements).
use super::instance::{Instance, IntermediateUpdate, Status};
use super::interface::ALL;
use super::state::{Func, Kind, State, VType};
use crate::fmi_common::exports::{panic_text, slice, slice_mut, text};
use libc::{c_char, c_int, c_void, size_t};
use std::cell::{Cell, UnsafeCell};
use std::ffi::CString;
use std::panic::{catch_unwind, AssertUnwindSafe};

pub type Fmi3Instance = *mut c_void;
pub type Fmi3String = *const c_char;
/// fmi3Boolean is C's bool: one byte. Read as a byte, so that any non-zero byte an importer
/// passes is true and none is undefined behaviour.
pub type Fmi3Boolean = u8;
pub type Fmi3Status = c_int;
pub type Fmi3ValueReference = u32;
pub type Fmi3FMUState = *mut c_void;

/// fmi3LogMessageCallback.
pub type LogMessageFn = unsafe extern "C" fn(*mut c_void, Fmi3Status, Fmi3String, Fmi3String);
/// fmi3IntermediateUpdateCallback: called by fmi3DoStep at the end of each accepted internal
/// step (4.2.2).
pub type IntermediateUpdateFn = unsafe extern "C" fn(
    *mut c_void,
    f64,
    Fmi3Boolean,
    Fmi3Boolean,
    Fmi3Boolean,
    Fmi3Boolean,
    *mut Fmi3Boolean,
    *mut f64,
);

/// The importer's logger and environment; the importer keeps both valid while the instance
/// lives.
struct CLogger {
    log: Option<LogMessageFn>,
    environment: *mut c_void,
}

// SAFETY: the callback is a plain C function the importer lets any thread call for this instance.
unsafe impl Send for CLogger {}

/// The importer's intermediate update callback and environment, valid while the instance lives.
struct CIntermediateUpdate {
    update: IntermediateUpdateFn,
    environment: *mut c_void,
}

// SAFETY: as for CLogger.
unsafe impl Send for CIntermediateUpdate {}

impl CIntermediateUpdate {
    /// Intermediate Update Mode at `t`: an accepted internal step (intermediateStepFinished),
    /// nothing to set (intermediateVariableSetRequested) or get (intermediateVariableGetAllowed:
    /// no variable has intermediateUpdate = true), and no early return (canReturnEarly, as
    /// canReturnEarlyAfterIntermediateUpdate is false), so earlyReturnRequested is not read.
    fn call(&self, t: f64) {
        let (mut early_return_requested, mut early_return_time) = (0, 0.0);
        // SAFETY: the importer's function and environment; both out-pointers are locals.
        unsafe {
            (self.update)(
                self.environment,
                t,
                0,
                0,
                1,
                0,
                &mut early_return_requested,
                &mut early_return_time,
            )
        }
    }
}

/// What the importer's fmi3Instance points to: the instance, and beside it whether a call of it
/// is running. A call from inside the running call's callbacks (the logger, the intermediate
/// update) would alias the instance that call holds; it is refused here, through the flag,
/// without touching the instance, and the running call fails once the callback has returned.
/// Cells: the importer calls an instance from one thread at a time (the standard's rule), and
/// the flag is read through the handle, never through the instance a running call holds.
struct Handle {
    running: Cell<bool>,
    /// The first function refused while a call ran.
    reentered: Cell<Option<&'static str>>,
    instance: UnsafeCell<Instance>,
}

impl Handle {
    /// Whether no call of this instance is running; else the refused call `f` is noted.
    #[inline]
    fn enter(&self, f: &'static str) -> bool {
        if self.running.get() {
            if self.reentered.get().is_none() {
                self.reentered.set(Some(f));
            }
            return false;
        }
        true
    }
}

/// # Safety
/// `c` is NULL or a live instance of this library.
unsafe fn handle<'a>(c: Fmi3Instance) -> Option<&'a Handle> {
    // SAFETY: a non-NULL instance is one fmi3Instantiate... returned and fmi3FreeInstance has
    // not released (the importer's obligation).
    unsafe { (c as *const Handle).as_ref() }
}

impl CLogger {
    fn call(&self, status: Status, category: &str, message: &str) {
        let Some(log) = self.log else { return };
        let category = CString::new(category).unwrap_or_default();
        let message = CString::new(message.replace('\0', " ")).unwrap_or_default();
        // SAFETY: both strings are NUL-terminated and outlive the call.
        unsafe {
            log(
                self.environment,
                status as Fmi3Status,
                category.as_ptr(),
                message.as_ptr(),
            )
        }
    }
}

/// Runs one FMI call on an instance: NULL check, the running-call check, the call-order check,
/// panic capture.
///
/// # Safety
/// `c` is NULL or a live instance of this library.
unsafe fn call(c: Fmi3Instance, f: Func, body: impl FnOnce(&mut Instance) -> Status) -> Fmi3Status {
    // SAFETY: the caller's promise.
    let Some(h) = (unsafe { handle(c) }) else {
        return Status::Error as Fmi3Status;
    };
    if !h.enter(f.name()) {
        return Status::Error as Fmi3Status;
    }
    h.running.set(true);
    // SAFETY: no other call of this instance is running (the flag just checked).
    let inst = unsafe { &mut *h.instance.get() };
    let result = catch_unwind(AssertUnwindSafe(|| {
        if let Err(s) = inst.enter(f) {
            return s;
        }
        #[cfg(feature = "test-hooks")]
        if std::mem::take(&mut inst.panic_on_next_call) {
            panic!("test hook: a panic forced inside {}", f.name());
        }
        let mut status = body(inst);
        // Read, not taken: the note is cleared after the call in every case, a panic too.
        if let Some(inner) = h.reentered.get() {
            status = inst.fail(f, &format!("{inner} was called on this instance from inside a callback of {} (logMessage or intermediateUpdate) and was refused: in Intermediate Update Mode only variables with intermediateUpdate = true may be got or set (4.2.2), and this FMU has none; no other function may be called from a callback", f.name()));
        }
        inst.trace(f, status);
        status
    }));
    // A note left by a call that panicked is dropped with it.
    h.reentered.set(None);
    h.running.set(false);
    match result {
        Ok(s) => s as Fmi3Status,
        Err(panic) => {
            let what = panic_text(panic.as_ref());
            let _ = catch_unwind(AssertUnwindSafe(|| {
                inst.fatal(f, &format!("internal error (panic): {what}"))
            }));
            inst.state = State::Fatal;
            Status::Fatal as Fmi3Status
        }
    }
}

fn null_argument(inst: &mut Instance, f: Func, name: &str) -> Status {
    inst.fail(
        f,
        &format!("argument {name} must not be NULL when its length is > 0"),
    )
}

/// Test builds only (feature `test-hooks`): the next FMI 3.0 call on this instance panics inside
/// the FMU, to prove the panic comes back as fmi3Fatal and the process lives on.
#[cfg(feature = "test-hooks")]
#[no_mangle]
pub unsafe extern "C" fn flexarm_fmi3_test_panic_on_next_call(c: Fmi3Instance) {
    // SAFETY: the caller's promise; called between calls, as the tests do.
    if let Some(h) = unsafe { handle(c) } {
        unsafe { (*h.instance.get()).panic_on_next_call = true };
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetVersion() -> Fmi3String {
    c"3.0".as_ptr()
}

/// The instantiation both interfaces share; NULL (with the reason logged) when refused.
///
/// # Safety
/// The strings are NULL or NUL-terminated; the callback and environment stay valid.
unsafe fn instantiate(
    f: &str,
    kind: Kind,
    instance_name: Fmi3String,
    token: Fmi3String,
    logging_on: Fmi3Boolean,
    event_mode: bool,
    n_intermediate: size_t,
    environment: *mut c_void,
    log: Option<LogMessageFn>,
    intermediate_update: Option<IntermediateUpdateFn>,
) -> Fmi3Instance {
    let made = catch_unwind(AssertUnwindSafe(|| {
        let log = CLogger { log, environment };
        let refuse = |why: &str| {
            log.call(Status::Error, "logStatusError", &format!("{f}: {why}"));
            None
        };
        // SAFETY: the caller's promise.
        let name = unsafe { text(instance_name) }.unwrap_or("");
        if name.trim().is_empty() {
            return refuse("instanceName must be a non-empty string (2.3)");
        }
        // SAFETY: the caller's promise.
        let Some(token) = (unsafe { text(token) }) else {
            return refuse("instantiationToken must not be NULL");
        };
        let Some(iface) = ALL.iter().find(|i| i.instantiation_token == token) else {
            let known: Vec<String> = ALL
                .iter()
                .map(|i| format!("{} {}", i.model_identifier, i.instantiation_token))
                .collect();
            return refuse(&format!(
                "instantiationToken {token} matches no FMI 3.0 model of this binary ({})",
                known.join(", ")
            ));
        };
        if n_intermediate > 0 {
            return refuse("requiredIntermediateVariables must be empty: no variable has intermediateUpdate = true (the intermediate update gives the time of each accepted internal step; no variable may be got or set in it)");
        }
        let update = intermediate_update.map(|update| {
            let update = CIntermediateUpdate {
                update,
                environment,
            };
            Box::new(move |t: f64| update.call(t)) as IntermediateUpdate
        });
        let instance = Instance::new(
            name,
            kind,
            iface,
            event_mode,
            Box::new(move |status, category, message| log.call(status, category, message)),
            logging_on != 0,
            update,
        );
        Some(Box::new(Handle {
            running: Cell::new(false),
            reentered: Cell::new(None),
            instance: UnsafeCell::new(instance),
        }))
    }));
    match made {
        Ok(Some(handle)) => Box::into_raw(handle) as Fmi3Instance,
        _ => std::ptr::null_mut(),
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instance_name: Fmi3String,
    instantiation_token: Fmi3String,
    // The FMUs ship no resources.
    _resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    instance_environment: *mut c_void,
    log_message: Option<LogMessageFn>,
) -> Fmi3Instance {
    // SAFETY: forwarded; the importer's promises.
    unsafe {
        instantiate(
            "fmi3InstantiateModelExchange",
            Kind::ModelExchange,
            instance_name,
            instantiation_token,
            logging_on,
            false,
            0,
            instance_environment,
            log_message,
            None,
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: Fmi3String,
    instantiation_token: Fmi3String,
    _resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    event_mode_used: Fmi3Boolean,
    // Accepted, and never used: fmi3DoStep does not return early.
    _early_return_allowed: Fmi3Boolean,
    _required_intermediate_variables: *const Fmi3ValueReference,
    n_required_intermediate_variables: size_t,
    instance_environment: *mut c_void,
    log_message: Option<LogMessageFn>,
    intermediate_update: Option<IntermediateUpdateFn>,
) -> Fmi3Instance {
    // SAFETY: forwarded; the importer's promises.
    unsafe {
        instantiate(
            "fmi3InstantiateCoSimulation",
            Kind::CoSimulation,
            instance_name,
            instantiation_token,
            logging_on,
            event_mode_used != 0,
            n_required_intermediate_variables,
            instance_environment,
            log_message,
            intermediate_update,
        )
    }
}

/// Scheduled Execution is not provided (no ScheduledExecution element): NULL, with the reason.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instance_name: Fmi3String,
    _instantiation_token: Fmi3String,
    _resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    _logging_on: Fmi3Boolean,
    instance_environment: *mut c_void,
    log_message: Option<LogMessageFn>,
    _clock_update: Option<unsafe extern "C" fn(*mut c_void)>,
    _lock_preemption: Option<unsafe extern "C" fn()>,
    _unlock_preemption: Option<unsafe extern "C" fn()>,
) -> Fmi3Instance {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let log = CLogger {
            log: log_message,
            environment: instance_environment,
        };
        log.call(Status::Error, "logStatusError", "fmi3InstantiateScheduledExecution: the modelDescription has no ScheduledExecution element (2.3: instantiate only an interface it declares)");
    }));
    std::ptr::null_mut()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(c: Fmi3Instance) {
    // Not from inside a callback of a call still running on it (see `Handle`).
    // SAFETY: the caller's promise.
    match unsafe { handle(c) } {
        Some(h) if h.enter("fmi3FreeInstance") => {}
        _ => return,
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: c came from Box::into_raw in instantiate and is freed only here, once.
        drop(unsafe { Box::from_raw(c as *mut Handle) });
    }));
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    c: Fmi3Instance,
    logging_on: Fmi3Boolean,
    n: size_t,
    categories: *const Fmi3String,
) -> Fmi3Status {
    let f = Func::SetDebugLogging;
    // SAFETY: the importer's promises (here and in every function below).
    unsafe {
        call(c, f, |inst| {
            let Some(list) = slice(categories, n) else {
                return null_argument(inst, f, "categories");
            };
            let mut names = Vec::with_capacity(list.len());
            for &p in list {
                match text(p) {
                    Some(s) => names.push(s),
                    None => return inst.fail(f, "a category is NULL or not UTF-8"),
                }
            }
            inst.set_debug_logging(logging_on != 0, &names)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterConfigurationMode(c: Fmi3Instance) -> Fmi3Status {
    unsafe {
        call(c, Func::EnterConfigurationMode, |i| {
            i.enter_configuration_mode()
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitConfigurationMode(c: Fmi3Instance) -> Fmi3Status {
    unsafe {
        call(c, Func::ExitConfigurationMode, |i| {
            i.exit_configuration_mode()
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    c: Fmi3Instance,
    tolerance_defined: Fmi3Boolean,
    tolerance: f64,
    start_time: f64,
    stop_time_defined: Fmi3Boolean,
    stop_time: f64,
) -> Fmi3Status {
    unsafe {
        call(c, Func::EnterInitializationMode, |i| {
            i.enter_initialization_mode(
                (tolerance_defined != 0).then_some(tolerance),
                start_time,
                (stop_time_defined != 0).then_some(stop_time),
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(c: Fmi3Instance) -> Fmi3Status {
    unsafe {
        call(c, Func::ExitInitializationMode, |i| {
            i.exit_initialization_mode()
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterEventMode(c: Fmi3Instance) -> Fmi3Status {
    unsafe { call(c, Func::EnterEventMode, |i| i.enter_event_mode()) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(c: Fmi3Instance) -> Fmi3Status {
    unsafe { call(c, Func::Terminate, |i| i.terminate()) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(c: Fmi3Instance) -> Fmi3Status {
    unsafe { call(c, Func::Reset, |i| i.reset()) }
}

/// # Safety
/// As for the exported functions.
unsafe fn get_typed<T: Copy>(
    c: Fmi3Instance,
    t: VType,
    vrs: *const Fmi3ValueReference,
    nvr: size_t,
    values: *mut T,
    n: size_t,
    body: impl FnOnce(&mut Instance, &[u32], &mut [T]) -> Status,
) -> Fmi3Status {
    let f = Func::Get(t);
    unsafe {
        call(c, f, |inst| {
            let Some(vrs) = slice(vrs, nvr) else {
                return null_argument(inst, f, "valueReferences");
            };
            let Some(out) = slice_mut(values, n) else {
                return null_argument(inst, f, "values");
            };
            body(inst, vrs, out)
        })
    }
}

/// # Safety
/// As for the exported functions.
unsafe fn set_typed<T: Copy>(
    c: Fmi3Instance,
    t: VType,
    vrs: *const Fmi3ValueReference,
    nvr: size_t,
    values: *const T,
    n: size_t,
    body: impl FnOnce(&mut Instance, &[u32], &[T]) -> Status,
) -> Fmi3Status {
    let f = Func::Set(t);
    unsafe {
        call(c, f, |inst| {
            let Some(vrs) = slice(vrs, nvr) else {
                return null_argument(inst, f, "valueReferences");
            };
            let Some(values) = slice(values, n) else {
                return null_argument(inst, f, "values");
            };
            body(inst, vrs, values)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    c: Fmi3Instance,
    vrs: *const u32,
    nvr: size_t,
    values: *mut f64,
    n: size_t,
) -> Fmi3Status {
    unsafe {
        get_typed(c, VType::Float64, vrs, nvr, values, n, |i, v, o| {
            i.get_float64(v, o)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    c: Fmi3Instance,
    vrs: *const u32,
    nvr: size_t,
    values: *const f64,
    n: size_t,
) -> Fmi3Status {
    unsafe {
        set_typed(c, VType::Float64, vrs, nvr, values, n, |i, v, x| {
            i.set_float64(v, x)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt32(
    c: Fmi3Instance,
    vrs: *const u32,
    nvr: size_t,
    values: *mut i32,
    n: size_t,
) -> Fmi3Status {
    unsafe {
        get_typed(c, VType::Int32, vrs, nvr, values, n, |i, v, o| {
            i.get_int32(v, o)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt32(
    c: Fmi3Instance,
    vrs: *const u32,
    nvr: size_t,
    values: *const i32,
    n: size_t,
) -> Fmi3Status {
    unsafe {
        set_typed(c, VType::Int32, vrs, nvr, values, n, |i, v, x| {
            i.set_int32(v, x)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetUInt64(
    c: Fmi3Instance,
    vrs: *const u32,
    nvr: size_t,
    values: *mut u64,
    n: size_t,
) -> Fmi3Status {
    unsafe {
        get_typed(c, VType::UInt64, vrs, nvr, values, n, |i, v, o| {
            i.get_uint64(v, o)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetUInt64(
    c: Fmi3Instance,
    vrs: *const u32,
    nvr: size_t,
    values: *const u64,
    n: size_t,
) -> Fmi3Status {
    unsafe {
        set_typed(c, VType::UInt64, vrs, nvr, values, n, |i, v, x| {
            i.set_uint64(v, x)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBoolean(
    c: Fmi3Instance,
    vrs: *const u32,
    nvr: size_t,
    values: *mut Fmi3Boolean,
    n: size_t,
) -> Fmi3Status {
    unsafe {
        get_typed(c, VType::Boolean, vrs, nvr, values, n, |i, v, o| {
            let mut flags = vec![false; o.len()];
            let s = i.get_boolean(v, &mut flags);
            for (slot, b) in o.iter_mut().zip(flags) {
                *slot = b as u8;
            }
            s
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(
    c: Fmi3Instance,
    vrs: *const u32,
    nvr: size_t,
    values: *const Fmi3Boolean,
    n: size_t,
) -> Fmi3Status {
    unsafe {
        set_typed(c, VType::Boolean, vrs, nvr, values, n, |i, v, x| {
            let flags: Vec<bool> = x.iter().map(|&b| b != 0).collect();
            i.set_boolean(v, &flags)
        })
    }
}

/// The types no variable of these FMUs has: the references are still checked.
macro_rules! untyped {
    ($get:ident, $set:ident, $t:ty, $vt:expr) => {
        #[no_mangle]
        pub unsafe extern "C" fn $get(
            c: Fmi3Instance,
            vrs: *const u32,
            nvr: size_t,
            values: *mut $t,
            n: size_t,
        ) -> Fmi3Status {
            unsafe {
                get_typed(c, $vt, vrs, nvr, values, n, |i, v, o| {
                    i.check_untyped(Func::Get($vt), $vt, v, o.len())
                })
            }
        }

        #[no_mangle]
        pub unsafe extern "C" fn $set(
            c: Fmi3Instance,
            vrs: *const u32,
            nvr: size_t,
            values: *const $t,
            n: size_t,
        ) -> Fmi3Status {
            unsafe {
                set_typed(c, $vt, vrs, nvr, values, n, |i, v, x| {
                    i.check_untyped(Func::Set($vt), $vt, v, x.len())
                })
            }
        }
    };
}

untyped!(fmi3GetFloat32, fmi3SetFloat32, f32, VType::Float32);
untyped!(fmi3GetInt8, fmi3SetInt8, i8, VType::Int8);
untyped!(fmi3GetUInt8, fmi3SetUInt8, u8, VType::UInt8);
untyped!(fmi3GetInt16, fmi3SetInt16, i16, VType::Int16);
untyped!(fmi3GetUInt16, fmi3SetUInt16, u16, VType::UInt16);
untyped!(fmi3GetUInt32, fmi3SetUInt32, u32, VType::UInt32);
untyped!(fmi3GetInt64, fmi3SetInt64, i64, VType::Int64);
untyped!(fmi3GetString, fmi3SetString, Fmi3String, VType::String);

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    c: Fmi3Instance,
    vrs: *const u32,
    nvr: size_t,
    _sizes: *mut size_t,
    values: *mut *const u8,
    n: size_t,
) -> Fmi3Status {
    unsafe {
        get_typed(c, VType::Binary, vrs, nvr, values, n, |i, v, o| {
            i.check_untyped(Func::Get(VType::Binary), VType::Binary, v, o.len())
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    c: Fmi3Instance,
    vrs: *const u32,
    nvr: size_t,
    _sizes: *const size_t,
    values: *const *const u8,
    n: size_t,
) -> Fmi3Status {
    unsafe {
        set_typed(c, VType::Binary, vrs, nvr, values, n, |i, v, x| {
            i.check_untyped(Func::Set(VType::Binary), VType::Binary, v, x.len())
        })
    }
}

/// The functions of features these FMUs do not declare (clocks, EvaluateDiscreteStates,
/// Scheduled Execution): fmi3Error with the reason, from the state table.
macro_rules! not_provided {
    ($name:ident, $f:expr, $($arg:ident: $ty:ty),*) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: Fmi3Instance, $($arg: $ty),*) -> Fmi3Status {
            $(let _ = $arg;)*
            unsafe { call(c, $f, |_| Status::Error) }
        }
    };
}

not_provided!(fmi3GetClock, Func::GetClock, vrs: *const u32, nvr: size_t, values: *mut Fmi3Boolean);
not_provided!(fmi3SetClock, Func::SetClock, vrs: *const u32, nvr: size_t, values: *const Fmi3Boolean);
not_provided!(fmi3GetIntervalDecimal, Func::GetIntervalDecimal, vrs: *const u32, nvr: size_t, intervals: *mut f64, qualifiers: *mut c_int);
not_provided!(fmi3GetIntervalFraction, Func::GetIntervalFraction, vrs: *const u32, nvr: size_t, counters: *mut u64, resolutions: *mut u64, qualifiers: *mut c_int);
not_provided!(fmi3GetShiftDecimal, Func::GetShiftDecimal, vrs: *const u32, nvr: size_t, shifts: *mut f64);
not_provided!(fmi3GetShiftFraction, Func::GetShiftFraction, vrs: *const u32, nvr: size_t, counters: *mut u64, resolutions: *mut u64);
not_provided!(fmi3SetIntervalDecimal, Func::SetIntervalDecimal, vrs: *const u32, nvr: size_t, intervals: *const f64);
not_provided!(fmi3SetIntervalFraction, Func::SetIntervalFraction, vrs: *const u32, nvr: size_t, counters: *const u64, resolutions: *const u64);
not_provided!(fmi3SetShiftDecimal, Func::SetShiftDecimal, vrs: *const u32, nvr: size_t, shifts: *const f64);
not_provided!(fmi3SetShiftFraction, Func::SetShiftFraction, vrs: *const u32, nvr: size_t, counters: *const u64, resolutions: *const u64);
not_provided!(fmi3EvaluateDiscreteStates, Func::EvaluateDiscreteStates,);
not_provided!(fmi3ActivateModelPartition, Func::ActivateModelPartition, clock: u32, activation_time: f64);

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    c: Fmi3Instance,
    dependent: u32,
    n: *mut size_t,
) -> Fmi3Status {
    let f = Func::GetNumberOfVariableDependencies;
    unsafe {
        call(c, f, |inst| {
            let Some(n) = n.as_mut() else {
                return inst.fail(f, "argument nDependencies must not be NULL");
            };
            match inst.dependencies(f, dependent) {
                Ok(rows) => {
                    *n = rows.len();
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetVariableDependencies(
    c: Fmi3Instance,
    dependent: u32,
    element_indices_of_dependent: *mut size_t,
    independents: *mut u32,
    element_indices_of_independents: *mut size_t,
    dependency_kinds: *mut c_int,
    n: size_t,
) -> Fmi3Status {
    let f = Func::GetVariableDependencies;
    unsafe {
        call(c, f, |inst| {
            let rows = match inst.dependencies(f, dependent) {
                Ok(rows) => rows,
                Err(s) => return s,
            };
            if n != rows.len() {
                return inst.fail(
                    f,
                    &format!(
                        "nDependencies = {n}, fmi3GetNumberOfVariableDependencies gives {}",
                        rows.len()
                    ),
                );
            }
            let (Some(a), Some(b), Some(d), Some(k)) = (
                slice_mut(element_indices_of_dependent, n),
                slice_mut(independents, n),
                slice_mut(element_indices_of_independents, n),
                slice_mut(dependency_kinds, n),
            ) else {
                return null_argument(inst, f, "a result buffer");
            };
            for (i, (e, vr, e2, kind)) in rows.into_iter().enumerate() {
                a[i] = e;
                b[i] = vr;
                d[i] = e2;
                k[i] = kind;
            }
            Status::Ok
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(c: Fmi3Instance, state: *mut Fmi3FMUState) -> Fmi3Status {
    let f = Func::GetFMUState;
    unsafe {
        call(c, f, |inst| {
            let Some(slot) = state.as_mut() else {
                return inst.fail(f, "argument FMUState must not be NULL");
            };
            let existing = (!slot.is_null()).then_some(*slot as usize);
            match inst.get_fmu_state(existing) {
                Ok(h) => {
                    *slot = h as Fmi3FMUState;
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(c: Fmi3Instance, state: Fmi3FMUState) -> Fmi3Status {
    unsafe { call(c, Func::SetFMUState, |i| i.set_fmu_state(state as usize)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(c: Fmi3Instance, state: *mut Fmi3FMUState) -> Fmi3Status {
    let f = Func::FreeFMUState;
    unsafe {
        call(c, f, |inst| {
            let Some(slot) = state.as_mut() else {
                return inst.fail(f, "argument FMUState must not be NULL");
            };
            if slot.is_null() {
                // 2.2.7: freeing a NULL FMUState is ignored.
                return Status::Ok;
            }
            let s = inst.free_fmu_state(*slot as usize);
            if s == Status::Ok {
                *slot = std::ptr::null_mut();
            }
            s
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    c: Fmi3Instance,
    state: Fmi3FMUState,
    size: *mut size_t,
) -> Fmi3Status {
    let f = Func::SerializedFMUStateSize;
    unsafe {
        call(c, f, |inst| {
            let Some(size) = size.as_mut() else {
                return inst.fail(f, "argument size must not be NULL");
            };
            match inst.serialized_bytes(f, state as usize) {
                Ok(b) => {
                    *size = b.len();
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    c: Fmi3Instance,
    state: Fmi3FMUState,
    out: *mut u8,
    size: size_t,
) -> Fmi3Status {
    let f = Func::SerializeFMUState;
    unsafe {
        call(c, f, |inst| {
            let bytes = match inst.serialized_bytes(f, state as usize) {
                Ok(b) => b,
                Err(s) => return s,
            };
            if size != bytes.len() {
                return inst.fail(
                    f,
                    &format!(
                        "size = {size}, fmi3SerializedFMUStateSize gives {}",
                        bytes.len()
                    ),
                );
            }
            let Some(out) = slice_mut(out, size) else {
                return null_argument(inst, f, "serializedState");
            };
            out.copy_from_slice(&bytes);
            Status::Ok
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    c: Fmi3Instance,
    bytes: *const u8,
    size: size_t,
    state: *mut Fmi3FMUState,
) -> Fmi3Status {
    let f = Func::DeserializeFMUState;
    unsafe {
        call(c, f, |inst| {
            let Some(bytes) = slice(bytes, size) else {
                return null_argument(inst, f, "serializedState");
            };
            let Some(slot) = state.as_mut() else {
                return inst.fail(f, "argument FMUState must not be NULL");
            };
            let existing = (!slot.is_null()).then_some(*slot as usize);
            match inst.deserialize_fmu_state(bytes, existing) {
                Ok(h) => {
                    *slot = h as Fmi3FMUState;
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

/// # Safety
/// As for the exported functions.
unsafe fn derivative(
    c: Fmi3Instance,
    f: Func,
    unknowns: *const u32,
    nu: size_t,
    knowns: *const u32,
    nk: size_t,
    seed: *const f64,
    ns: size_t,
    sensitivity: *mut f64,
    nsens: size_t,
) -> Fmi3Status {
    unsafe {
        call(c, f, |inst| {
            let (Some(u), Some(k), Some(s), Some(out)) = (
                slice(unknowns, nu),
                slice(knowns, nk),
                slice(seed, ns),
                slice_mut(sensitivity, nsens),
            ) else {
                return null_argument(inst, f, "unknowns, knowns, seed or sensitivity");
            };
            match f {
                Func::GetAdjointDerivative => inst.adjoint_derivative(u, k, s, out),
                _ => inst.directional_derivative(u, k, s, out),
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
    c: Fmi3Instance,
    unknowns: *const u32,
    nu: size_t,
    knowns: *const u32,
    nk: size_t,
    seed: *const f64,
    ns: size_t,
    sensitivity: *mut f64,
    nsens: size_t,
) -> Fmi3Status {
    unsafe {
        derivative(
            c,
            Func::GetDirectionalDerivative,
            unknowns,
            nu,
            knowns,
            nk,
            seed,
            ns,
            sensitivity,
            nsens,
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetAdjointDerivative(
    c: Fmi3Instance,
    unknowns: *const u32,
    nu: size_t,
    knowns: *const u32,
    nk: size_t,
    seed: *const f64,
    ns: size_t,
    sensitivity: *mut f64,
    nsens: size_t,
) -> Fmi3Status {
    unsafe {
        derivative(
            c,
            Func::GetAdjointDerivative,
            unknowns,
            nu,
            knowns,
            nk,
            seed,
            ns,
            sensitivity,
            nsens,
        )
    }
}

/// # Safety
/// `p` is NULL or points to a writable fmi3Boolean.
unsafe fn put(p: *mut Fmi3Boolean, v: bool) {
    // SAFETY: the caller's promise.
    if let Some(p) = unsafe { p.as_mut() } {
        *p = v as u8;
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    c: Fmi3Instance,
    discrete_states_need_update: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    nominals_changed: *mut Fmi3Boolean,
    values_changed: *mut Fmi3Boolean,
    next_event_time_defined: *mut Fmi3Boolean,
    next_event_time: *mut f64,
) -> Fmi3Status {
    let f = Func::UpdateDiscreteStates;
    unsafe {
        call(c, f, |inst| {
            let outs = [
                discrete_states_need_update,
                terminate_simulation,
                nominals_changed,
                values_changed,
                next_event_time_defined,
            ];
            if outs.iter().any(|p| p.is_null()) || next_event_time.is_null() {
                return inst.fail(f, "its output arguments must not be NULL");
            }
            let (s, u) = inst.update_discrete_states();
            put(discrete_states_need_update, u.discrete_states_need_update);
            put(terminate_simulation, u.terminate_simulation);
            put(nominals_changed, u.nominals_of_continuous_states_changed);
            put(values_changed, u.values_of_continuous_states_changed);
            put(next_event_time_defined, u.next_event_time_defined);
            *next_event_time = u.next_event_time;
            s
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(c: Fmi3Instance) -> Fmi3Status {
    unsafe {
        call(c, Func::EnterContinuousTimeMode, |i| {
            i.enter_continuous_time_mode()
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
    c: Fmi3Instance,
    _no_set_fmu_state_prior_to_current_point: Fmi3Boolean,
    enter_event_mode: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
) -> Fmi3Status {
    let f = Func::CompletedIntegratorStep;
    unsafe {
        call(c, f, |inst| {
            if enter_event_mode.is_null() || terminate_simulation.is_null() {
                return inst.fail(f, "enterEventMode and terminateSimulation must not be NULL");
            }
            let (s, enter, terminate) = inst.completed_integrator_step();
            put(enter_event_mode, enter);
            put(terminate_simulation, terminate);
            s
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetTime(c: Fmi3Instance, time: f64) -> Fmi3Status {
    unsafe { call(c, Func::SetTime, |i| i.set_time(time)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetContinuousStates(
    c: Fmi3Instance,
    x: *const f64,
    n: size_t,
) -> Fmi3Status {
    let f = Func::SetContinuousStates;
    unsafe {
        call(c, f, |inst| match slice(x, n) {
            Some(x) => inst.set_continuous_states(x),
            None => null_argument(inst, f, "continuousStates"),
        })
    }
}

/// # Safety
/// As for the exported functions.
unsafe fn vector_out(
    c: Fmi3Instance,
    f: Func,
    out: *mut f64,
    n: size_t,
    body: fn(&mut Instance, &mut [f64]) -> Status,
) -> Fmi3Status {
    unsafe {
        call(c, f, |inst| match slice_mut(out, n) {
            Some(out) => body(inst, out),
            None => null_argument(inst, f, "the result vector"),
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
    c: Fmi3Instance,
    out: *mut f64,
    n: size_t,
) -> Fmi3Status {
    unsafe {
        vector_out(c, Func::GetContinuousStateDerivatives, out, n, |i, o| {
            i.get_derivatives(o)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetEventIndicators(
    c: Fmi3Instance,
    out: *mut f64,
    n: size_t,
) -> Fmi3Status {
    unsafe {
        vector_out(c, Func::GetEventIndicators, out, n, |i, o| {
            i.get_event_indicators(o)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStates(
    c: Fmi3Instance,
    out: *mut f64,
    n: size_t,
) -> Fmi3Status {
    unsafe {
        vector_out(c, Func::GetContinuousStates, out, n, |i, o| {
            i.get_continuous_states(o)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
    c: Fmi3Instance,
    out: *mut f64,
    n: size_t,
) -> Fmi3Status {
    unsafe {
        vector_out(c, Func::GetNominalsOfContinuousStates, out, n, |i, o| {
            i.get_nominals(o)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
    c: Fmi3Instance,
    n: *mut size_t,
) -> Fmi3Status {
    let f = Func::GetNumberOfEventIndicators;
    unsafe {
        call(c, f, |inst| match n.as_mut() {
            Some(n) => {
                *n = 0;
                Status::Ok
            }
            None => inst.fail(f, "argument nEventIndicators must not be NULL"),
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
    c: Fmi3Instance,
    n: *mut size_t,
) -> Fmi3Status {
    let f = Func::GetNumberOfContinuousStates;
    unsafe {
        call(c, f, |inst| match n.as_mut() {
            Some(n) => {
                *n = inst.number_of_continuous_states();
                Status::Ok
            }
            None => inst.fail(f, "argument nContinuousStates must not be NULL"),
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterStepMode(c: Fmi3Instance) -> Fmi3Status {
    unsafe {
        call(c, Func::EnterStepMode, |i| {
            i.state = State::StepMode;
            Status::Ok
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetOutputDerivatives(
    c: Fmi3Instance,
    vrs: *const u32,
    nvr: size_t,
    orders: *const i32,
    _values: *mut f64,
    n: size_t,
) -> Fmi3Status {
    let f = Func::GetOutputDerivatives;
    unsafe {
        call(c, f, |inst| match (slice(vrs, nvr), slice(orders, nvr)) {
            (Some(v), Some(o)) => inst.get_output_derivatives(v, o, n),
            _ => null_argument(inst, f, "valueReferences or orders"),
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    c: Fmi3Instance,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior_to_current_point: Fmi3Boolean,
    event_handling_needed: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    early_return: *mut Fmi3Boolean,
    last_successful_time: *mut f64,
) -> Fmi3Status {
    let f = Func::DoStep;
    unsafe {
        call(c, f, |inst| {
            let outs = [event_handling_needed, terminate_simulation, early_return];
            if outs.iter().any(|p| p.is_null()) || last_successful_time.is_null() {
                return inst.fail(f, "eventHandlingNeeded, terminateSimulation, earlyReturn and lastSuccessfulTime must not be NULL");
            }
            let (s, r) = inst.do_step(current_communication_point, communication_step_size);
            put(event_handling_needed, r.event_handling_needed);
            put(terminate_simulation, r.terminate_simulation);
            put(early_return, r.early_return);
            *last_successful_time = r.last_successful_time;
            s
        })
    }
}
