//! The Model Exchange functions of the C boundary (FMI 2.0 3.2).

use super::{call, null_argument, slice, slice_mut, Fmi2Boolean, Fmi2Component, Fmi2Status};
use crate::fmi2::instance::EventInfo;
use crate::fmi2::state::Func;
use libc::size_t;

/// fmi2EventInfo (3.2.2).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct Fmi2EventInfo {
    pub new_discrete_states_needed: Fmi2Boolean,
    pub terminate_simulation: Fmi2Boolean,
    pub nominals_of_continuous_states_changed: Fmi2Boolean,
    pub values_of_continuous_states_changed: Fmi2Boolean,
    pub next_event_time_defined: Fmi2Boolean,
    pub next_event_time: f64,
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterEventMode(c: Fmi2Component) -> Fmi2Status {
    call(c, Func::EnterEventMode, |inst| inst.enter_event_mode())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2NewDiscreteStates(
    c: Fmi2Component,
    info: *mut Fmi2EventInfo,
) -> Fmi2Status {
    call(c, Func::NewDiscreteStates, |inst| {
        // SAFETY: a non-NULL pointer to the importer's fmi2EventInfo.
        let Some(out) = (unsafe { info.as_mut() }) else {
            return inst.fail(
                Func::NewDiscreteStates,
                "argument fmi2eventInfo must not be NULL",
            );
        };
        let mut e = EventInfo::default();
        let status = inst.new_discrete_states(&mut e);
        *out = Fmi2EventInfo {
            new_discrete_states_needed: e.new_discrete_states_needed as Fmi2Boolean,
            terminate_simulation: e.terminate_simulation as Fmi2Boolean,
            nominals_of_continuous_states_changed: e.nominals_of_continuous_states_changed
                as Fmi2Boolean,
            values_of_continuous_states_changed: e.values_of_continuous_states_changed
                as Fmi2Boolean,
            next_event_time_defined: e.next_event_time_defined as Fmi2Boolean,
            next_event_time: e.next_event_time,
        };
        status
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: Fmi2Component) -> Fmi2Status {
    call(c, Func::EnterContinuousTimeMode, |inst| {
        inst.enter_continuous_time_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: Fmi2Component,
    // Permits discarding history; these models keep none.
    _no_set_prior: Fmi2Boolean,
    enter_event_mode: *mut Fmi2Boolean,
    terminate_simulation: *mut Fmi2Boolean,
) -> Fmi2Status {
    let f = Func::CompletedIntegratorStep;
    call(c, f, |inst| {
        // SAFETY: non-NULL pointers to the importer's fmi2Booleans.
        let (Some(enter), Some(terminate)) = (unsafe { enter_event_mode.as_mut() }, unsafe {
            terminate_simulation.as_mut()
        }) else {
            return inst.fail(
                f,
                "arguments enterEventMode and terminateSimulation must not be NULL",
            );
        };
        let (status, e, t) = inst.completed_integrator_step();
        *enter = e as Fmi2Boolean;
        *terminate = t as Fmi2Boolean;
        status
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetTime(c: Fmi2Component, time: f64) -> Fmi2Status {
    call(c, Func::SetTime, |inst| inst.set_time(time))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetContinuousStates(
    c: Fmi2Component,
    x: *const f64,
    nx: size_t,
) -> Fmi2Status {
    let f = Func::SetContinuousStates;
    call(c, f, |inst| match slice(x, nx) {
        Some(x) => inst.set_continuous_states(x),
        None => null_argument(inst, f, "x"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetContinuousStates(
    c: Fmi2Component,
    x: *mut f64,
    nx: size_t,
) -> Fmi2Status {
    let f = Func::GetContinuousStates;
    call(c, f, |inst| match slice_mut(x, nx) {
        Some(x) => inst.get_continuous_states(x),
        None => null_argument(inst, f, "x"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: Fmi2Component,
    x_nominal: *mut f64,
    nx: size_t,
) -> Fmi2Status {
    let f = Func::GetNominalsOfContinuousStates;
    call(c, f, |inst| match slice_mut(x_nominal, nx) {
        Some(x) => inst.get_nominals(x),
        None => null_argument(inst, f, "x_nominal"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDerivatives(
    c: Fmi2Component,
    derivatives: *mut f64,
    nx: size_t,
) -> Fmi2Status {
    let f = Func::GetDerivatives;
    call(c, f, |inst| match slice_mut(derivatives, nx) {
        Some(dx) => inst.get_derivatives(dx),
        None => null_argument(inst, f, "derivatives"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetEventIndicators(
    c: Fmi2Component,
    indicators: *mut f64,
    ni: size_t,
) -> Fmi2Status {
    let f = Func::GetEventIndicators;
    call(c, f, |inst| match slice_mut(indicators, ni) {
        Some(z) => inst.get_event_indicators(z),
        None => null_argument(inst, f, "eventIndicators"),
    })
}
