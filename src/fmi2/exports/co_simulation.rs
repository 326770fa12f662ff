//! The Co-Simulation functions of the C boundary (FMI 2.0 4.2).

use super::{call, Fmi2Boolean, Fmi2Component, Fmi2Status, Fmi2String};
use crate::fmi2::instance::Status;
use crate::fmi2::state::Func;
use libc::{c_int, size_t};

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Fmi2Component,
    _vr: *const u32,
    n: size_t,
    _order: *const c_int,
    _value: *const f64,
) -> Fmi2Status {
    // No derivatives at all is a valid call that asks for nothing.
    call(c, Func::SetRealInputDerivatives, |inst| match n {
        0 => Status::Ok,
        _ => inst.unsupported(
            Func::SetRealInputDerivatives,
            "canInterpolateInputs is false: inputs are held over a step",
        ),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Fmi2Component,
    _vr: *const u32,
    n: size_t,
    _order: *const c_int,
    _value: *mut f64,
) -> Fmi2Status {
    call(c, Func::GetRealOutputDerivatives, |inst| match n {
        0 => Status::Ok,
        _ => inst.unsupported(
            Func::GetRealOutputDerivatives,
            "maxOutputDerivativeOrder is 0",
        ),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    tc: f64,
    h: f64,
    _no_set_prior: Fmi2Boolean,
) -> Fmi2Status {
    // noSetFMUStatePriorToCurrentPoint only permits discarding history; this FMU keeps none.
    call(c, Func::DoStep, |inst| inst.do_step(tc, h))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
    // Never allowed: fmi2DoStep is synchronous, so no step is ever in progress.
    call(c, Func::CancelStep, |_| Status::Error)
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: Fmi2Component,
    _kind: c_int,
    value: *mut Fmi2Status,
) -> Fmi2Status {
    call(c, Func::GetStatus, |inst| {
        if value.is_null() {
            return inst.fail(Func::GetStatus, "argument value must not be NULL");
        }
        inst.log(
            Status::Discard,
            "fmi2GetStatus: no asynchronous step is ever pending",
        );
        Status::Discard
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut f64,
) -> Fmi2Status {
    call(c, Func::GetRealStatus, |inst| {
        // SAFETY: a non-NULL pointer to the importer's fmi2Real.
        let Some(value) = (unsafe { value.as_mut() }) else {
            return inst.fail(Func::GetRealStatus, "argument value must not be NULL");
        };
        if kind == 2 {
            *value = inst.last_successful_time();
            Status::Ok
        } else {
            inst.log(
                Status::Discard,
                &format!("fmi2GetRealStatus: status kind {kind} has no Real value"),
            );
            Status::Discard
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut c_int,
) -> Fmi2Status {
    call(c, Func::GetIntegerStatus, |inst| {
        if value.is_null() {
            return inst.fail(Func::GetIntegerStatus, "argument value must not be NULL");
        }
        inst.log(
            Status::Discard,
            &format!("fmi2GetIntegerStatus: status kind {kind} has no Integer value"),
        );
        Status::Discard
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    call(c, Func::GetBooleanStatus, |inst| {
        // SAFETY: a non-NULL pointer to the importer's fmi2Boolean.
        let Some(value) = (unsafe { value.as_mut() }) else {
            return inst.fail(Func::GetBooleanStatus, "argument value must not be NULL");
        };
        if kind == 3 {
            // fmi2Terminated: after a refused or failed step (fmi2Discard) the slave cannot go on
            // from its state, and says so; fmpy, for one, then ends the run at
            // fmi2LastSuccessfulTime instead of stepping into an error.
            *value = (inst.state == crate::fmi2::state::State::StepFailed) as Fmi2Boolean;
            Status::Ok
        } else {
            inst.log(
                Status::Discard,
                &format!("fmi2GetBooleanStatus: status kind {kind} has no Boolean value"),
            );
            Status::Discard
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2String,
) -> Fmi2Status {
    call(c, Func::GetStringStatus, |inst| {
        if value.is_null() {
            return inst.fail(Func::GetStringStatus, "argument value must not be NULL");
        }
        inst.log(
            Status::Discard,
            &format!("fmi2GetStringStatus: status kind {kind} has no String value"),
        );
        Status::Discard
    })
}
