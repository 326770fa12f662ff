//! Calls the exported FMI functions in-process, the way an importer does, with a logger that
//! records what the FMU says (instance name included).
#![allow(dead_code)]

mod fmi;

pub use fmi::*;
use libc::c_int;
use std::ffi::CString;

pub const OK: c_int = 0;
pub const WARNING: c_int = 1;
pub const DISCARD: c_int = 2;
pub const ERROR: c_int = 3;
pub const FATAL: c_int = 4;

/// The recording logger: the library's own (`exports::recorder`), so it lives once.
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

/// A small deterministic generator (xorshift64*), for random states without a dependency.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        bits as f64 / (1u64 << 53) as f64
    }

    /// Uniform in (-scale, scale).
    pub fn sym(&mut self, scale: f64) -> f64 {
        (2.0 * self.next() - 1.0) * scale
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        fmi2FreeInstance(self.c);
    }
}
