//! The C boundary: every exported fmi2 function, common ones here, the Model Exchange and
//! Co-Simulation ones in `model_exchange` and `co_simulation`. The only `unsafe` of the crate is in this module: it
//! turns the importer's pointers into Rust references and slices after checking them, catches
//! every panic (returned as fmi2Fatal), and hands the call to the safe `Instance`.
//!
//! Every exported function is `unsafe extern "C"`: its safety conditions are the standard's
//! (2.1): a component that fmi2Instantiate returned and fmi2FreeInstance has not released, and
//! arrays and pointers valid for the lengths given.

#![allow(non_snake_case, clippy::missing_safety_doc)]

pub mod co_simulation;
pub mod model_exchange;

pub use co_simulation::*;
pub use model_exchange::*;

use super::instance::{Instance, Status};
use super::state::{Func, Kind, State};
use crate::fmi_common::exports::panic_text;
use crate::fmi_common::exports::{slice, slice_mut, text};
use crate::interface::BaseType;
use libc::{c_char, c_int, c_void, size_t};
use std::ffi::CString;
use std::panic::{catch_unwind, AssertUnwindSafe};

pub type Fmi2Component = *mut c_void;
pub type Fmi2String = *const c_char;
pub type Fmi2Boolean = c_int;
pub type Fmi2Status = c_int;

/// fmi2CallbackLogger.
pub type LoggerFn =
    unsafe extern "C" fn(*mut c_void, Fmi2String, Fmi2Status, Fmi2String, Fmi2String, ...);

#[repr(C)]
pub struct CallbackFunctions {
    pub logger: Option<LoggerFn>,
    pub allocate_memory: Option<unsafe extern "C" fn(size_t, size_t) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, Fmi2Status)>,
    pub component_environment: *mut c_void,
}

/// The importer's logger and environment; the importer promises both stay valid while the
/// instance lives (FMI 2.0 2.1.5).
struct CLogger {
    logger: LoggerFn,
    environment: *mut c_void,
    instance_name: CString,
}

// SAFETY: the logger is a plain C function the importer lets any thread call for this instance.
unsafe impl Send for CLogger {}

impl CLogger {
    /// The message is passed as the format itself, every '%' doubled, and no variable
    /// arguments: so a logger reads it the same whether or not it is variadic, on every C
    /// calling convention (fixed arguments travel alike in both), even one defined without them.
    fn call(&self, status: Status, category: &str, message: &str) {
        let category = CString::new(category).unwrap_or_default();
        let format =
            CString::new(message.replace('\0', " ").replace('%', "%%")).unwrap_or_default();
        // SAFETY: all strings are NUL-terminated and outlive the call; the format has no
        // directive, so the logger reads no variable argument.
        unsafe {
            (self.logger)(
                self.environment,
                self.instance_name.as_ptr(),
                status as Fmi2Status,
                category.as_ptr(),
                format.as_ptr(),
            )
        }
    }
}

/// # Safety
/// `c` is NULL or a live component of this library.
unsafe fn instance<'a>(c: Fmi2Component) -> Option<&'a mut Instance> {
    // SAFETY: a non-NULL component is one fmi2Instantiate returned and fmi2FreeInstance has
    // not yet released (the importer's obligation, 2.1.5).
    unsafe { (c as *mut Instance).as_mut() }
}

/// Runs one FMI call on an instance: NULL check, the call-order check, panic capture.
///
/// # Safety
/// `c` is NULL or a live component of this library.
pub(super) unsafe fn call(
    c: Fmi2Component,
    f: Func,
    body: impl FnOnce(&mut Instance) -> Status,
) -> Fmi2Status {
    let Some(inst) = instance(c) else {
        return Status::Error as Fmi2Status;
    };
    let result = catch_unwind(AssertUnwindSafe(|| {
        if let Err(s) = inst.enter(f) {
            return s;
        }
        #[cfg(feature = "test-hooks")]
        if std::mem::take(&mut inst.panic_on_next_call) {
            panic!("test hook: a panic forced inside {}", f.name());
        }
        let status = body(inst);
        inst.trace(f, status);
        status
    }));
    match result {
        Ok(s) => s as Fmi2Status,
        Err(panic) => {
            let what = panic_text(panic.as_ref());
            let _ = catch_unwind(AssertUnwindSafe(|| {
                inst.fatal(f, &format!("internal error (panic): {what}"))
            }));
            inst.state = State::Fatal;
            Status::Fatal as Fmi2Status
        }
    }
}

pub(super) fn null_argument(inst: &mut Instance, f: Func, name: &str) -> Status {
    inst.fail(
        f,
        &format!("argument {name} must not be NULL when its length is > 0"),
    )
}

/// Test builds only (feature `test-hooks`): the next FMI call on this instance panics inside the
/// FMU, to prove the panic comes back as fmi2Fatal and the process lives on.
#[cfg(feature = "test-hooks")]
#[no_mangle]
pub unsafe extern "C" fn flexarm_test_panic_on_next_call(c: Fmi2Component) {
    if let Some(inst) = instance(c) {
        inst.panic_on_next_call = true;
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetTypesPlatform() -> Fmi2String {
    c"default".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetVersion() -> Fmi2String {
    c"2.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: Fmi2String,
    fmu_type: c_int,
    guid: Fmi2String,
    // The FMUs ship no resources; fmpy's container FMU passes NULL here, so it is not required.
    _resource_location: Fmi2String,
    functions: *const CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    let made = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: a non-NULL pointer to the importer's callback struct (2.1.5).
        let functions = unsafe { functions.as_ref() }?;
        let logger = functions.logger?;
        let name = text(instance_name).unwrap_or("");
        let log = CLogger {
            logger,
            environment: functions.component_environment,
            instance_name: CString::new(name).unwrap_or_default(),
        };
        let refuse = |why: &str| {
            log.call(
                Status::Error,
                "logStatusError",
                &format!("fmi2Instantiate: {why}"),
            );
            None
        };
        if instance_name.is_null() || name.is_empty() {
            return refuse("instanceName must be a non-empty string");
        }
        let Some(kind) = Kind::from_fmi(fmu_type) else {
            return refuse(&format!(
                "fmuType = {fmu_type} is neither fmi2ModelExchange (0) nor fmi2CoSimulation (1)"
            ));
        };
        let Some(guid) = text(guid) else {
            return refuse("fmuGUID must not be NULL");
        };
        let Some(model) = crate::blocks::by_guid(guid) else {
            let known: Vec<String> = crate::blocks::all()
                .map(|r| format!("{} {}", r.interface.model_identifier, r.interface.guid))
                .collect();
            return refuse(&format!(
                "fmuGUID {guid} matches no model of this binary ({})",
                known.join(", ")
            ));
        };
        let instance = Instance::new(
            name,
            kind,
            model.interface,
            model.create,
            Box::new(move |status, category, message| log.call(status, category, message)),
            logging_on != 0,
        );
        Some(Box::new(instance))
    }));
    match made {
        Ok(Some(instance)) => Box::into_raw(instance) as Fmi2Component,
        _ => std::ptr::null_mut(),
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: c came from Box::into_raw in fmi2Instantiate and is freed only here, once.
        drop(unsafe { Box::from_raw(c as *mut Instance) });
    }));
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    n: size_t,
    categories: *const Fmi2String,
) -> Fmi2Status {
    call(c, Func::SetDebugLogging, |inst| {
        let Some(list) = slice(categories, n) else {
            return null_argument(inst, Func::SetDebugLogging, "categories");
        };
        let mut names = Vec::with_capacity(list.len());
        for &p in list {
            match text(p) {
                Some(s) => names.push(s),
                None => return inst.fail(Func::SetDebugLogging, "a category is NULL or not UTF-8"),
            }
        }
        inst.set_debug_logging(logging_on != 0, &names)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    tolerance_defined: Fmi2Boolean,
    tolerance: f64,
    start_time: f64,
    stop_time_defined: Fmi2Boolean,
    stop_time: f64,
) -> Fmi2Status {
    call(c, Func::SetupExperiment, |inst| {
        inst.setup_experiment(
            (tolerance_defined != 0).then_some(tolerance),
            start_time,
            (stop_time_defined != 0).then_some(stop_time),
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    call(c, Func::EnterInitializationMode, |inst| {
        inst.enter_initialization_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    call(c, Func::ExitInitializationMode, |inst| {
        inst.exit_initialization_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    call(c, Func::Terminate, |inst| inst.terminate())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    call(c, Func::Reset, |inst| inst.reset())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: Fmi2Component,
    vr: *const u32,
    n: size_t,
    value: *mut f64,
) -> Fmi2Status {
    call(c, Func::GetReal, |inst| {
        match (slice(vr, n), slice_mut(value, n)) {
            (Some(vr), Some(value)) => inst.get_real(vr, value),
            (None, _) => null_argument(inst, Func::GetReal, "vr"),
            (_, None) => null_argument(inst, Func::GetReal, "value"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Fmi2Component,
    vr: *const u32,
    n: size_t,
    value: *mut c_int,
) -> Fmi2Status {
    call(c, Func::GetInteger, |inst| {
        match (slice(vr, n), slice_mut(value, n)) {
            (Some(vr), Some(value)) => inst.get_integer(vr, value),
            (None, _) => null_argument(inst, Func::GetInteger, "vr"),
            (_, None) => null_argument(inst, Func::GetInteger, "value"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Fmi2Component,
    vr: *const u32,
    n: size_t,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    call(c, Func::GetBoolean, |inst| {
        match (slice(vr, n), slice_mut(value, n)) {
            (Some(vr), Some(value)) => inst.get_boolean(vr, value),
            (None, _) => null_argument(inst, Func::GetBoolean, "vr"),
            (_, None) => null_argument(inst, Func::GetBoolean, "value"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const u32,
    n: size_t,
    value: *mut Fmi2String,
) -> Fmi2Status {
    call(c, Func::GetString, |inst| {
        match (slice(vr, n), slice_mut(value, n)) {
            (Some(vr), Some(_)) => inst.check_untyped(Func::GetString, BaseType::String, vr),
            (None, _) => null_argument(inst, Func::GetString, "vr"),
            (_, None) => null_argument(inst, Func::GetString, "value"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: Fmi2Component,
    vr: *const u32,
    n: size_t,
    value: *const f64,
) -> Fmi2Status {
    call(c, Func::SetReal, |inst| {
        match (slice(vr, n), slice(value, n)) {
            (Some(vr), Some(value)) => inst.set_real(vr, value),
            (None, _) => null_argument(inst, Func::SetReal, "vr"),
            (_, None) => null_argument(inst, Func::SetReal, "value"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Fmi2Component,
    vr: *const u32,
    n: size_t,
    value: *const c_int,
) -> Fmi2Status {
    call(c, Func::SetInteger, |inst| {
        match (slice(vr, n), slice(value, n)) {
            (Some(vr), Some(value)) => inst.set_integer(vr, value),
            (None, _) => null_argument(inst, Func::SetInteger, "vr"),
            (_, None) => null_argument(inst, Func::SetInteger, "value"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Fmi2Component,
    vr: *const u32,
    n: size_t,
    value: *const Fmi2Boolean,
) -> Fmi2Status {
    call(c, Func::SetBoolean, |inst| {
        match (slice(vr, n), slice(value, n)) {
            (Some(vr), Some(value)) => inst.set_boolean(vr, value),
            (None, _) => null_argument(inst, Func::SetBoolean, "vr"),
            (_, None) => null_argument(inst, Func::SetBoolean, "value"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const u32,
    n: size_t,
    value: *const Fmi2String,
) -> Fmi2Status {
    call(c, Func::SetString, |inst| {
        match (slice(vr, n), slice(value, n)) {
            (Some(vr), Some(_)) => inst.check_untyped(Func::SetString, BaseType::String, vr),
            (None, _) => null_argument(inst, Func::SetString, "vr"),
            (_, None) => null_argument(inst, Func::SetString, "value"),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, state: *mut *mut c_void) -> Fmi2Status {
    call(c, Func::GetFMUstate, |inst| {
        // SAFETY: a non-NULL pointer to the importer's fmi2FMUstate variable.
        let Some(slot) = (unsafe { state.as_mut() }) else {
            return inst.fail(Func::GetFMUstate, "argument FMUstate must not be NULL");
        };
        let existing = (!slot.is_null()).then_some(*slot as usize);
        match inst.get_fmu_state(existing) {
            Ok(handle) => {
                *slot = handle as *mut c_void;
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, state: *mut c_void) -> Fmi2Status {
    call(c, Func::SetFMUstate, |inst| {
        inst.set_fmu_state(state as usize)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Fmi2Component, state: *mut *mut c_void) -> Fmi2Status {
    call(c, Func::FreeFMUstate, |inst| {
        // SAFETY: a non-NULL pointer to the importer's fmi2FMUstate variable.
        let Some(slot) = (unsafe { state.as_mut() }) else {
            return inst.fail(Func::FreeFMUstate, "argument FMUstate must not be NULL");
        };
        if slot.is_null() {
            return Status::Ok; // 2.1.8: freeing a NULL state does nothing.
        }
        let s = inst.free_fmu_state(*slot as usize);
        if s == Status::Ok {
            *slot = std::ptr::null_mut();
        }
        s
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Fmi2Component,
    state: *mut c_void,
    size: *mut size_t,
) -> Fmi2Status {
    call(c, Func::SerializedFMUstateSize, |inst| {
        // SAFETY: a non-NULL pointer to the importer's size_t.
        let Some(size) = (unsafe { size.as_mut() }) else {
            return inst.fail(
                Func::SerializedFMUstateSize,
                "argument size must not be NULL",
            );
        };
        match inst.serialized_bytes(Func::SerializedFMUstateSize, state as usize) {
            Ok(bytes) => {
                *size = bytes.len();
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Fmi2Component,
    state: *mut c_void,
    out: *mut c_char,
    size: size_t,
) -> Fmi2Status {
    call(c, Func::SerializeFMUstate, |inst| {
        let bytes = match inst.serialized_bytes(Func::SerializeFMUstate, state as usize) {
            Ok(b) => b,
            Err(s) => return s,
        };
        if size < bytes.len() {
            let need = bytes.len();
            return inst.fail(
                Func::SerializeFMUstate,
                &format!("size = {size} is less than fmi2SerializedFMUstateSize = {need}"),
            );
        }
        let Some(out) = slice_mut(out as *mut u8, bytes.len()) else {
            return null_argument(inst, Func::SerializeFMUstate, "serializedState");
        };
        out.copy_from_slice(&bytes);
        Status::Ok
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Fmi2Component,
    bytes: *const c_char,
    size: size_t,
    state: *mut *mut c_void,
) -> Fmi2Status {
    call(c, Func::DeSerializeFMUstate, |inst| {
        let Some(bytes) = slice(bytes as *const u8, size) else {
            return null_argument(inst, Func::DeSerializeFMUstate, "serializedState");
        };
        // SAFETY: a non-NULL pointer to the importer's fmi2FMUstate variable.
        let Some(slot) = (unsafe { state.as_mut() }) else {
            return inst.fail(
                Func::DeSerializeFMUstate,
                "argument FMUstate must not be NULL",
            );
        };
        let existing = (!slot.is_null()).then_some(*slot as usize);
        match inst.deserialize_fmu_state(bytes, existing) {
            Ok(handle) => {
                *slot = handle as *mut c_void;
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    unknown: *const u32,
    n_unknown: size_t,
    known: *const u32,
    n_known: size_t,
    dv_known: *const f64,
    dv_unknown: *mut f64,
) -> Fmi2Status {
    let f = Func::GetDirectionalDerivative;
    call(c, f, |inst| {
        match (
            slice(unknown, n_unknown),
            slice(known, n_known),
            slice(dv_known, n_known),
            slice_mut(dv_unknown, n_unknown),
        ) {
            (Some(u), Some(k), Some(dk), Some(du)) => inst.directional_derivative(u, k, dk, du),
            (None, ..) => null_argument(inst, f, "vUnknown_ref"),
            (_, None, ..) => null_argument(inst, f, "vKnown_ref"),
            (_, _, None, _) => null_argument(inst, f, "dvKnown"),
            _ => null_argument(inst, f, "dvUnknown"),
        }
    })
}
