//! The memory check: many full lifecycles of both FMUs through the exported C
//! functions, for valgrind (scripts/leakcheck.sh) or any leak checker.
//!
//! Each cycle, for FlexibleArm and ArmController: fmi2Instantiate, fmi2SetupExperiment,
//! fmi2Enter/ExitInitializationMode, set every input (the plant's torque, the controller's
//! references and measurements), 3 x fmi2DoStep, read every output, fmi2GetFMUstate,
//! fmi2SerializedFMUstateSize + fmi2SerializeFMUstate, fmi2DeSerializeFMUstate,
//! fmi2SetFMUstate, fmi2FreeFMUstate of both states, one more fmi2GetFMUstate left for
//! fmi2FreeInstance to release, a few logged errors (logging on in every other cycle), and
//! fmi2FreeInstance; every other cycle as Model Exchange (fmi2SetTime, fmi2SetContinuousStates,
//! fmi2GetDerivatives, fmi2GetDirectionalDerivative, fmi2CompletedIntegratorStep instead of
//! fmi2DoStep).
//!
//! Every fifth cycle also runs both FMI 3.0 FMUs the same way (n_modes = 8 in the first, then 1,
//! 2, 3 in turn: building the equations of many modes costs tens of milliseconds, a hundred times
//! that under valgrind, and the memory handled is the same at every N): instantiate,
//! Configuration Mode, initialization, steps or the Model Exchange calls, directional and
//! adjoint derivatives, variable dependencies, FMU states got, serialized, deserialized, set and
//! freed (one left for fmi3FreeInstance), a logged error, fmi3Reset, fmi3FreeInstance; the
//! Co-Simulation cycles with an intermediate update callback.
//!
//! Usage: cargo run --release --example lifecycle -- [CYCLES]     (default 10000)

use flexarm_fmu::interface::{arm_controller, flexible_arm, BaseType, Causality, Interface};
use flexarm_fmu::test_kit::fmi2::*;
use libc::{c_char, c_int, c_void};
use std::ptr::null_mut;
use std::time::Instant;

const OK: c_int = 0;

fn check(what: &str, s: c_int) {
    assert_eq!(s, OK, "{what} returned {s}");
}

/// Advances the instance by h from t: fmi2DoStep, or one explicit Euler step over the Model
/// Exchange calls.
fn advance(c: Fmi2Component, me: bool, nx: usize, t: f64, h: f64) {
    if !me {
        return check("fmi2DoStep", fmi2DoStep(c, t, h, 0));
    }
    let (mut x, mut dx) = (vec![0.0; nx], vec![0.0; nx]);
    check(
        "fmi2GetContinuousStates",
        fmi2GetContinuousStates(c, x.as_mut_ptr(), nx),
    );
    check(
        "fmi2GetDerivatives",
        fmi2GetDerivatives(c, dx.as_mut_ptr(), nx),
    );
    for (a, b) in x.iter_mut().zip(&dx) {
        *a += h * b;
    }
    check("fmi2SetTime", fmi2SetTime(c, t + h));
    check(
        "fmi2SetContinuousStates",
        fmi2SetContinuousStates(c, x.as_ptr(), nx),
    );
    let (mut enter, mut terminate) = (0, 0);
    check(
        "fmi2CompletedIntegratorStep",
        fmi2CompletedIntegratorStep(c, 1, &mut enter, &mut terminate),
    );
}

fn cycle(interface: &Interface, k: usize, recorder: &Recorder) {
    let me = k % 2 == 1;
    let nx = interface.states.len();
    let callbacks = recorder.callbacks();
    let name = std::ffi::CString::new(format!("lifecycle{k}")).unwrap();
    let guid = std::ffi::CString::new(interface.guid).unwrap();
    let c = fmi2Instantiate(
        name.as_ptr(),
        if me { 0 } else { 1 },
        guid.as_ptr(),
        c"file:///tmp".as_ptr(),
        &callbacks,
        0,
        (k % 2) as c_int,
    );
    assert!(
        !c.is_null(),
        "fmi2Instantiate of {} failed",
        interface.model_identifier
    );
    drop(name); // the FMU copies the name

    check(
        "fmi2SetupExperiment",
        fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0),
    );
    check(
        "fmi2EnterInitializationMode",
        fmi2EnterInitializationMode(c),
    );
    check("fmi2ExitInitializationMode", fmi2ExitInitializationMode(c));
    if me {
        let mut info = Fmi2EventInfo::default();
        check("fmi2NewDiscreteStates", fmi2NewDiscreteStates(c, &mut info));
        check(
            "fmi2EnterContinuousTimeMode",
            fmi2EnterContinuousTimeMode(c),
        );
    }

    let real = |causality| -> Vec<u32> {
        interface
            .variables
            .iter()
            .filter(|v| v.causality == causality && v.ty.base() == BaseType::Real)
            .map(|v| v.vr)
            .collect()
    };
    let inputs = real(Causality::Input);
    let outputs = real(Causality::Output);
    let values: Vec<f64> = inputs.iter().map(|_| 0.1 + (k % 7) as f64 * 0.1).collect();
    check(
        "fmi2SetReal",
        fmi2SetReal(c, inputs.as_ptr(), inputs.len(), values.as_ptr()),
    );
    let h = 1e-3;
    for i in 0..3 {
        advance(c, me, nx, i as f64 * h, h);
    }
    // The exact derivatives of every output with respect to every input.
    let mut partials = vec![0.0; outputs.len()];
    let seed = vec![1.0; inputs.len()];
    check(
        "fmi2GetDirectionalDerivative",
        fmi2GetDirectionalDerivative(
            c,
            outputs.as_ptr(),
            outputs.len(),
            inputs.as_ptr(),
            inputs.len(),
            seed.as_ptr(),
            partials.as_mut_ptr(),
        ),
    );
    let mut out = vec![0.0; outputs.len()];
    check(
        "fmi2GetReal",
        fmi2GetReal(c, outputs.as_ptr(), outputs.len(), out.as_mut_ptr()),
    );
    assert!(out.iter().all(|x| x.is_finite()));

    // FMU state: get, serialize, deserialize, set, free.
    let mut state: *mut c_void = null_mut();
    check("fmi2GetFMUstate", fmi2GetFMUstate(c, &mut state));
    let mut size = 0;
    check(
        "fmi2SerializedFMUstateSize",
        fmi2SerializedFMUstateSize(c, state, &mut size),
    );
    let mut bytes = vec![0u8; size];
    check(
        "fmi2SerializeFMUstate",
        fmi2SerializeFMUstate(c, state, bytes.as_mut_ptr() as *mut c_char, size),
    );
    let mut restored: *mut c_void = null_mut();
    check(
        "fmi2DeSerializeFMUstate",
        fmi2DeSerializeFMUstate(c, bytes.as_ptr() as *const c_char, size, &mut restored),
    );
    check("fmi2SetFMUstate", fmi2SetFMUstate(c, restored));
    advance(c, me, nx, 3.0 * h, h);
    check("fmi2FreeFMUstate", fmi2FreeFMUstate(c, &mut state));
    check("fmi2FreeFMUstate", fmi2FreeFMUstate(c, &mut restored));

    // A state left for fmi2FreeInstance to release.
    let mut leftover: *mut c_void = null_mut();
    check("fmi2GetFMUstate", fmi2GetFMUstate(c, &mut leftover));

    // Errors allocate their messages; they must be released too.
    let mut bad = 0.0;
    assert_ne!(fmi2GetReal(c, &u32::MAX, 1, &mut bad), OK);
    assert_ne!(
        fmi2DeSerializeFMUstate(c, bytes.as_ptr() as *const c_char, size / 2, &mut restored),
        OK
    );

    fmi2FreeInstance(c);
}

/// One FMI 3.0 lifecycle (see the module comment).
/// Intermediate updates the Co-Simulation cycles were given.
static UPDATES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

// The importer's side of a C boundary: it writes through the pointer the FMU passes.
#[allow(unsafe_code)]
extern "C" fn count_update(
    _env: *mut c_void,
    _t: f64,
    _set_requested: u8,
    _get_allowed: u8,
    _finished: u8,
    _can_return_early: u8,
    early_return_requested: *mut u8,
    _early_return_time: *mut f64,
) {
    // SAFETY: the FMU passes a valid out-pointer.
    unsafe { *early_return_requested = 0 };
    UPDATES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
}

fn cycle3(iface: &'static flexarm_fmu::fmi3::interface::Fmi3Interface, k: usize, n: u64) {
    use flexarm_fmu::test_kit::fmi3::{x, Fmu3, Iface};
    let me = k % 2 == 1;
    let fmu = match me {
        true => Fmu3::new(iface, Iface::ME),
        // Co-Simulation with the intermediate update callback.
        false => Fmu3::try_new_with_update(
            iface,
            Iface::CS,
            iface.instantiation_token,
            "lifecycle",
            Some(count_update),
        )
        .expect("instantiated"),
    };
    check("n_modes", fmu.set_n_modes(n));
    let plant = iface.model_identifier == "FlexibleArm";
    let input = if plant { "torque" } else { "theta" };
    check("fmi3SetFloat64", fmu.set(input, &[0.2]));
    fmu.initialize();
    let nx = if plant { 2 + 2 * n as usize } else { 0 };
    let output = if plant { "delta" } else { "torque" };
    {
        if me {
            check(
                "fmi3EnterContinuousTimeMode",
                x::fmi3EnterContinuousTimeMode(fmu.c),
            );
            let (mut xs, mut dx) = (vec![0.0; nx], vec![0.0; nx]);
            for i in 0..3 {
                check(
                    "fmi3GetContinuousStates",
                    x::fmi3GetContinuousStates(fmu.c, xs.as_mut_ptr(), nx),
                );
                check(
                    "fmi3GetContinuousStateDerivatives",
                    x::fmi3GetContinuousStateDerivatives(fmu.c, dx.as_mut_ptr(), nx),
                );
                for (a, b) in xs.iter_mut().zip(&dx) {
                    *a += 1e-3 * b;
                }
                check("fmi3SetTime", x::fmi3SetTime(fmu.c, 1e-3 * (i + 1) as f64));
                check(
                    "fmi3SetContinuousStates",
                    x::fmi3SetContinuousStates(fmu.c, xs.as_ptr(), nx),
                );
                let (mut a, mut b) = (0u8, 0u8);
                check(
                    "fmi3CompletedIntegratorStep",
                    x::fmi3CompletedIntegratorStep(fmu.c, 1, &mut a, &mut b),
                );
            }
        } else {
            // Short steps: the stepper's own steps follow the fastest mode (thousands of rad/s
            // with 8 modes), and this is a memory check, not a simulation.
            for i in 0..3 {
                check("fmi3DoStep", fmu.step(1e-5 * i as f64, 1e-5));
            }
        }
        let values = fmu.get(output);
        assert!(values.iter().all(|v| v.is_finite()));
        let (u, kn) = (fmu.vr(output), fmu.vr(input));
        let m = values.len();
        let (seed, mut jw, mut vj) = (vec![1.0; m], vec![0.0; m], [0.0]);
        check(
            "fmi3GetDirectionalDerivative",
            x::fmi3GetDirectionalDerivative(
                fmu.c,
                &u,
                1,
                &kn,
                1,
                [1.0].as_ptr(),
                1,
                jw.as_mut_ptr(),
                m,
            ),
        );
        check(
            "fmi3GetAdjointDerivative",
            x::fmi3GetAdjointDerivative(fmu.c, &u, 1, &kn, 1, seed.as_ptr(), m, vj.as_mut_ptr(), 1),
        );
        let mut count = 0;
        check(
            "fmi3GetNumberOfVariableDependencies",
            x::fmi3GetNumberOfVariableDependencies(fmu.c, u, &mut count),
        );
        let (mut a, mut b, mut c, mut d) = (
            vec![0; count],
            vec![0; count],
            vec![0; count],
            vec![0; count],
        );
        check(
            "fmi3GetVariableDependencies",
            x::fmi3GetVariableDependencies(
                fmu.c,
                u,
                a.as_mut_ptr(),
                b.as_mut_ptr(),
                c.as_mut_ptr(),
                d.as_mut_ptr(),
                count,
            ),
        );
        let (mut s1, mut s2, mut left) = (null_mut(), null_mut(), null_mut());
        check("fmi3GetFMUState", x::fmi3GetFMUState(fmu.c, &mut s1));
        let mut size = 0;
        check(
            "fmi3SerializedFMUStateSize",
            x::fmi3SerializedFMUStateSize(fmu.c, s1, &mut size),
        );
        let mut bytes = vec![0u8; size];
        check(
            "fmi3SerializeFMUState",
            x::fmi3SerializeFMUState(fmu.c, s1, bytes.as_mut_ptr(), size),
        );
        check(
            "fmi3DeserializeFMUState",
            x::fmi3DeserializeFMUState(fmu.c, bytes.as_ptr(), size, &mut s2),
        );
        check("fmi3SetFMUState", x::fmi3SetFMUState(fmu.c, s2));
        check("fmi3FreeFMUState", x::fmi3FreeFMUState(fmu.c, &mut s1));
        check("fmi3FreeFMUState", x::fmi3FreeFMUState(fmu.c, &mut s2));
        check("fmi3GetFMUState", x::fmi3GetFMUState(fmu.c, &mut left));
        // A logged error (Initialization Mode cannot be entered again), then a reset.
        assert_eq!(fmu.enter_init(), 3);
        check("fmi3Reset", x::fmi3Reset(fmu.c));
    }
    fmu.free();
}

fn main() {
    let cycles: usize = std::env::args()
        .nth(1)
        .map(|a| a.parse().expect("CYCLES must be a number"))
        .unwrap_or(10_000);
    let started = Instant::now();
    let recorder = Recorder::default();
    let mut messages = 0;
    let mut fmi3_time = std::time::Duration::ZERO;
    for k in 0..cycles {
        for interface in [&flexible_arm::INTERFACE, &arm_controller::INTERFACE] {
            cycle(interface, k, &recorder);
            messages += recorder.len();
            recorder.clear();
        }
        if k % 5 == 0 {
            let n = if k == 0 { 8 } else { [1, 2, 3][(k / 5) % 3] };
            let began = Instant::now();
            for iface in flexarm_fmu::fmi3::interface::ALL {
                cycle3(iface, k / 5, n);
            }
            fmi3_time += began.elapsed();
        }
    }
    println!(
        "lifecycle: {cycles} cycles x 2 FMI 2.0 FMUs, {} x 2 FMI 3.0 FMUs, in {:.2?}, the FMI 3.0 ones {:.2?} of it ({messages} FMI 2.0 log messages, {} FMI 3.0 intermediate updates)",
        cycles.div_ceil(5),
        started.elapsed(),
        fmi3_time,
        UPDATES.load(std::sync::atomic::Ordering::Relaxed)
    );
}
