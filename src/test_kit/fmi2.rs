//! The FMI 2.0 side of the test kit: safe-signature wrappers of the exported functions, with the
//! same names, and `Fmu`, an instance made through them with a `Recorder` as its logger. Each
//! wrapper forwards to the `unsafe extern "C"` export: the callers keep the standard's pointer
//! rules (valid component, arrays as long as the lengths given), which is what the exports'
//! safety conditions ask.
#![allow(
    non_snake_case,
    clippy::not_unsafe_ptr_arg_deref,
    clippy::too_many_arguments
)]

use crate::fmi2::exports as x;

pub use crate::fmi2::exports::Fmi2EventInfo;
pub use crate::fmi2::exports::{
    CallbackFunctions, Fmi2Boolean, Fmi2Component, Fmi2Status, Fmi2String, LoggerFn,
};
pub use crate::test_kit::recorder::{LogEntry, Recorder};
pub use crate::test_kit::{Rng, DISCARD, ERROR, FATAL, OK, WARNING};
use libc::{c_char, c_int, c_void, size_t};
use std::ffi::CString;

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

/// The bytes of a string the FMU returned (fmi2GetVersion, fmi2GetTypesPlatform, fmi2GetString):
/// NUL-terminated and alive while the FMU is, or NULL (None).
pub fn fmu_string(p: Fmi2String) -> Option<Vec<u8>> {
    // SAFETY: the FMU's strings are NUL-terminated and live at least until its next call.
    (!p.is_null()).then(|| unsafe { std::ffi::CStr::from_ptr(p) }.to_bytes().to_vec())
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

/// The recording logger of an instance.
pub type Log = Recorder;

pub fn callbacks(log: &Log) -> Box<CallbackFunctions> {
    Box::new(log.callbacks())
}

pub struct Fmu {
    pub c: Fmi2Component,
    pub log: Box<Log>,
    _callbacks: Box<CallbackFunctions>,
}

// The tests move instances to threads; each is used by one thread at a time.
unsafe impl Send for Fmu {}

impl Fmu {
    pub fn instantiate(guid: &str) -> Option<Fmu> {
        Self::instantiate_with("test", 1, guid)
    }

    /// The two-mode FlexibleArm, a Co-Simulation instance.
    pub fn plant() -> Fmu {
        Self::instantiate(crate::interface::flexible_arm::INTERFACE.guid)
            .expect("the plant instantiates")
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
        self.log.entries().into_iter().map(|e| e.message).collect()
    }

    /// The validity breaches the FMU reported, in order: (rule, hard, logger status, message).
    /// A soft one is "... entered the soft validity breach NAME ...", a hard one "... breaks the
    /// hard validity limit NAME (...)".
    pub fn breaches(&self) -> Vec<(String, bool, i32, String)> {
        let mut out = Vec::new();
        for e in self.log.entries() {
            for (key, hard) in [
                ("soft validity breach ", false),
                ("hard validity limit ", true),
            ] {
                if let Some(i) = e.message.find(key) {
                    let rest = &e.message[i + key.len()..];
                    let name: String = rest
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    out.push((name, hard, e.status, e.message.clone()));
                }
            }
        }
        out
    }

    /// The soft breaches reported, by rule name, in order.
    pub fn soft_breaches(&self) -> Vec<String> {
        let b = self.breaches().into_iter();
        b.filter(|b| !b.1).map(|b| b.0).collect()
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

    /// Co-Simulation steps of the plant: `steps` steps of h from t0, the torque set to torque(t)
    /// before each, every one fmi2OK; the time reached.
    pub fn run_torque(&self, t0: f64, h: f64, steps: usize, torque: impl Fn(f64) -> f64) -> f64 {
        let vr = crate::interface::flexible_arm::vr::TORQUE;
        let mut t = t0;
        for i in 0..steps {
            assert_eq!(self.set_real(vr, torque(t)), OK);
            assert_eq!(self.step(t, h), OK, "{:?}", self.messages());
            t = t0 + (i + 1) as f64 * h;
        }
        t
    }

    pub fn set_integer(&self, vr: u32, v: c_int) -> c_int {
        fmi2SetInteger(self.c, &vr, 1, &v)
    }

    pub fn step(&self, t: f64, h: f64) -> c_int {
        fmi2DoStep(self.c, t, h, 1)
    }

    /// Into the Fatal state through the test-only panic hook (a panic inside fmi2Reset); false
    /// in a build without the hooks.
    pub fn make_fatal(&self) -> bool {
        #[cfg(feature = "test-hooks")]
        {
            flexarm_test_panic_on_next_call(self.c);
            assert_eq!(fmi2Reset(self.c), FATAL);
            true
        }
        #[cfg(not(feature = "test-hooks"))]
        false
    }

    /// A Model Exchange instance.
    pub fn instantiate_me(guid: &str) -> Option<Fmu> {
        Self::instantiate_with("test", 0, guid)
    }

    /// Model Exchange: through initialization and the initial event iteration into
    /// Continuous-Time Mode.
    pub fn start_continuous_time(&self) {
        self.initialize();
        let mut info = Fmi2EventInfo::default();
        assert_eq!(fmi2NewDiscreteStates(self.c, &mut info), OK);
        assert_eq!(info.new_discrete_states_needed, 0);
        assert_eq!(
            fmi2EnterContinuousTimeMode(self.c),
            OK,
            "{:?}",
            self.messages()
        );
    }

    pub fn set_states(&self, x: &[f64]) -> c_int {
        fmi2SetContinuousStates(self.c, x.as_ptr(), x.len())
    }

    pub fn states(&self, nx: usize) -> Vec<f64> {
        let mut x = vec![f64::NAN; nx];
        assert_eq!(fmi2GetContinuousStates(self.c, x.as_mut_ptr(), nx), OK);
        x
    }

    pub fn derivatives(&self, nx: usize) -> Vec<f64> {
        let mut dx = vec![f64::NAN; nx];
        assert_eq!(
            fmi2GetDerivatives(self.c, dx.as_mut_ptr(), nx),
            OK,
            "{:?}",
            self.messages()
        );
        dx
    }

    /// fmi2GetDirectionalDerivative: J(unknowns, knowns) seed.
    pub fn directional(&self, unknowns: &[u32], knowns: &[u32], seed: &[f64]) -> Vec<f64> {
        let mut out = vec![f64::NAN; unknowns.len()];
        assert_eq!(
            fmi2GetDirectionalDerivative(
                self.c,
                unknowns.as_ptr(),
                unknowns.len(),
                knowns.as_ptr(),
                knowns.len(),
                seed.as_ptr(),
                out.as_mut_ptr()
            ),
            OK,
            "{:?}",
            self.messages()
        );
        out
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        fmi2FreeInstance(self.c);
    }
}
