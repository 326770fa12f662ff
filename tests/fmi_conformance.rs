//! FMI 2.0 conformance, table-driven: every function in every state of the co-simulation state
//! machine, argument checks, logging categories, numerical faults and panics.

use flexarm_fmu::interface::{arm_controller, flexible_arm};
use flexarm_fmu::test_kit::fmi2::*;
use libc::{c_char, c_int, c_void};
use std::ptr::{null, null_mut};

use flexible_arm::vr;

#[derive(Debug, Clone, Copy, PartialEq)]
enum S {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
    Fatal,
}

const STATES: [S; 7] = [
    S::Instantiated,
    S::InitializationMode,
    S::StepComplete,
    S::StepFailed,
    S::Terminated,
    S::Error,
    S::Fatal,
];

fn state_name(s: S) -> &'static str {
    match s {
        S::Instantiated => "Instantiated",
        S::InitializationMode => "InitializationMode",
        S::StepComplete => "StepComplete",
        S::StepFailed => "StepFailed",
        S::Terminated => "Terminated",
        S::Error => "Error",
        S::Fatal => "Fatal",
    }
}

/// An instance brought into state `s`, and an FMU state handle made before (valid in any state).
fn in_state(guid: &str, s: S) -> Option<(Fmu, *mut c_void)> {
    let fmu = Fmu::instantiate(guid).unwrap();
    let mut handle = null_mut();
    assert_eq!(fmi2GetFMUstate(fmu.c, &mut handle), OK);
    let plant = guid == flexible_arm::INTERFACE.guid;
    match s {
        // fmi2EnterInitializationMode also needs a prior fmi2SetupExperiment (2.1.6).
        S::Instantiated => assert_eq!(fmu.setup(None, 0.0, None), OK),
        S::InitializationMode => {
            assert_eq!(fmu.setup(None, 0.0, None), OK);
            assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        }
        S::StepComplete => fmu.initialize(),
        S::StepFailed => {
            if !plant {
                return None; // the controller has no integration that can stop short
            }
            fmu.initialize();
            // Finite, so accepted; the accelerations overflow, and the step stops short.
            assert_eq!(fmu.set_real(vr::TORQUE, 1e308), OK);
            assert_eq!(fmu.step(0.0, 1e-3), DISCARD, "{:?}", fmu.messages());
        }
        S::Terminated => {
            fmu.initialize();
            assert_eq!(fmi2Terminate(fmu.c), OK);
        }
        S::Error => {
            let out = if plant {
                vr::THETA
            } else {
                arm_controller::vr::TORQUE
            };
            assert_eq!(fmu.set_real(out, 1.0), ERROR);
        }
        S::Fatal => {
            if !fmu.make_fatal() {
                return None;
            }
        }
    }
    Some((fmu, handle))
}

type Call = fn(&Fmu, *mut c_void) -> c_int;

/// Each function with valid arguments, and where the standard allows it (4.2.4, columns
/// Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error, Fatal).
fn calls(plant: bool) -> Vec<(&'static str, &'static str, Call)> {
    let out_vr = if plant {
        vr::THETA
    } else {
        arm_controller::vr::TORQUE
    };
    let in_vr = if plant {
        vr::TORQUE
    } else {
        arm_controller::vr::THETA
    };
    let _ = (out_vr, in_vr);
    let mut v: Vec<(&'static str, &'static str, Call)> = vec![
        ("fmi2SetDebugLogging", "xxxxxx.", |f, _| {
            fmi2SetDebugLogging(f.c, 1, 0, null())
        }),
        ("fmi2SetupExperiment", "x......", |f, _| {
            f.setup(None, 0.0, None)
        }),
        ("fmi2EnterInitializationMode", "x......", |f, _| {
            fmi2EnterInitializationMode(f.c)
        }),
        ("fmi2ExitInitializationMode", ".x.....", |f, _| {
            fmi2ExitInitializationMode(f.c)
        }),
        ("fmi2Terminate", "..xx...", |f, _| fmi2Terminate(f.c)),
        ("fmi2Reset", "xxxxxx.", |f, _| fmi2Reset(f.c)),
        ("fmi2GetInteger", ".xxxxx.", |f, _| {
            fmi2GetInteger(f.c, null(), 0, null_mut())
        }),
        ("fmi2GetBoolean", ".xxxxx.", |f, _| {
            fmi2GetBoolean(f.c, null(), 0, null_mut())
        }),
        ("fmi2GetString", ".xxxxx.", |f, _| {
            fmi2GetString(f.c, null(), 0, null_mut())
        }),
        ("fmi2SetInteger", "xxx....", |f, _| {
            fmi2SetInteger(f.c, null(), 0, null())
        }),
        ("fmi2SetBoolean", "xxx....", |f, _| {
            fmi2SetBoolean(f.c, null(), 0, null())
        }),
        ("fmi2SetString", "xxx....", |f, _| {
            fmi2SetString(f.c, null(), 0, null())
        }),
        ("fmi2GetFMUstate", "xxxxxx.", |f, _| {
            fmi2GetFMUstate(f.c, &mut null_mut())
        }),
        ("fmi2SetFMUstate", "xxxxxx.", |f, h| fmi2SetFMUstate(f.c, h)),
        ("fmi2FreeFMUstate", "xxxxxx.", |f, h| {
            fmi2FreeFMUstate(f.c, &mut { h })
        }),
        ("fmi2SerializedFMUstateSize", "xxxxxx.", |f, h| {
            fmi2SerializedFMUstateSize(f.c, h, &mut 0)
        }),
        ("fmi2SerializeFMUstate", "xxxxxx.", |f, h| {
            let mut buf = vec![0 as c_char; 4096];
            fmi2SerializeFMUstate(f.c, h, buf.as_mut_ptr(), buf.len())
        }),
        ("fmi2DeSerializeFMUstate", "xxxxxx.", |f, _| {
            fmi2DeSerializeFMUstate(f.c, [0 as c_char; 16].as_ptr(), 16, &mut null_mut())
        }),
        ("fmi2GetDirectionalDerivative", ".xxxxx.", |f, _| {
            fmi2GetDirectionalDerivative(f.c, null(), 0, null(), 0, null(), null_mut())
        }),
        ("fmi2SetRealInputDerivatives", "xxx....", |f, _| {
            fmi2SetRealInputDerivatives(f.c, null(), 0, null(), null())
        }),
        ("fmi2GetRealOutputDerivatives", "..xxxx.", |f, _| {
            fmi2GetRealOutputDerivatives(f.c, null(), 0, null(), null_mut())
        }),
        ("fmi2DoStep", "..x....", |f, _| {
            fmi2DoStep(f.c, 0.0, 1e-3, 0)
        }),
        ("fmi2CancelStep", ".......", |f, _| fmi2CancelStep(f.c)),
        ("fmi2GetStatus", "..xxx..", |f, _| {
            fmi2GetStatus(f.c, 0, &mut 0)
        }),
        ("fmi2GetRealStatus", "..xxx..", |f, _| {
            fmi2GetRealStatus(f.c, 2, &mut 0.0)
        }),
        ("fmi2GetIntegerStatus", "..xxx..", |f, _| {
            fmi2GetIntegerStatus(f.c, 0, &mut 0)
        }),
        ("fmi2GetBooleanStatus", "..xxx..", |f, _| {
            fmi2GetBooleanStatus(f.c, 3, &mut 0)
        }),
        ("fmi2GetStringStatus", "..xxx..", |f, _| {
            fmi2GetStringStatus(f.c, 1, &mut null())
        }),
    ];
    if plant {
        v.push(("fmi2GetReal", ".xxxxx.", |f, _| {
            fmi2GetReal(f.c, &vr::THETA, 1, &mut 0.0)
        }));
        v.push(("fmi2SetReal", "xxx....", |f, _| {
            fmi2SetReal(f.c, &vr::TORQUE, 1, &0.5)
        }));
    } else {
        v.push(("fmi2GetReal", ".xxxxx.", |f, _| {
            fmi2GetReal(f.c, &arm_controller::vr::TORQUE, 1, &mut 0.0)
        }));
        v.push(("fmi2SetReal", "xxx....", |f, _| {
            fmi2SetReal(f.c, &arm_controller::vr::THETA, 1, &0.5)
        }));
    }
    v
}

#[test]
fn every_function_in_every_state_follows_the_state_machine() {
    let mut checked = 0;
    for guid in [flexible_arm::INTERFACE.guid, arm_controller::INTERFACE.guid] {
        let plant = guid == flexible_arm::INTERFACE.guid;
        for (name, allowed, call) in calls(plant) {
            for (i, &s) in STATES.iter().enumerate() {
                let Some((fmu, handle)) = in_state(guid, s) else {
                    continue;
                };
                let before = fmu.messages().len();
                let status = call(&fmu, handle);
                let new: Vec<String> = fmu.messages()[before..].to_vec();
                let illegal = new.iter().any(|m| m.contains("illegal call sequence"));
                if allowed.as_bytes()[i] == b'x' {
                    assert!(!illegal, "{name} in {s:?} is allowed, but: {new:?}");
                    assert!(status != FATAL, "{name} in {s:?}: {new:?}");
                } else {
                    let expected = if s == S::Fatal { FATAL } else { ERROR };
                    assert_eq!(status, expected, "{name} in {s:?} must be refused: {new:?}");
                    assert!(
                        illegal && new.iter().any(|m| m.contains(name) && m.contains(state_name(s))),
                        "{name} in {s:?}: the message must name the rule, function and state: {new:?}"
                    );
                    // After fmi2Error the instance is in the Error state: stepping is refused.
                    if s != S::Fatal {
                        assert_eq!(fmi2DoStep(fmu.c, 0.0, 1e-3, 0), ERROR);
                        assert!(
                            fmu.last_message().contains("not allowed in state Error"),
                            "{:?}",
                            fmu.messages()
                        );
                        // ...and fmi2Reset brings it back, as the standard allows.
                        assert_eq!(fmi2Reset(fmu.c), OK);
                        fmu.initialize();
                        assert_eq!(fmi2DoStep(fmu.c, 0.0, 1e-3, 0), OK);
                    }
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 300, "{checked} cells");
}

/// Needs the test-only panic hook: `cargo test --features test-hooks` (scripts/test.sh does).
#[cfg(feature = "test-hooks")]
#[test]
fn fatal_leaves_only_free_instance() {
    {
        let (fmu, _) = in_state(flexible_arm::INTERFACE.guid, S::Fatal).unwrap();
        assert!(fmu.last_message().contains("panic"), "{:?}", fmu.messages());
        assert_eq!(fmi2Reset(fmu.c), FATAL);
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), FATAL);
        // The process lives on and other instances are unaffected.
        let other = Fmu::instantiate(flexible_arm::INTERFACE.guid).unwrap();
        other.initialize();
        assert_eq!(other.step(0.0, 1e-3), OK);
    } // dropping frees the fatal instance: fmi2FreeInstance is always accepted
}

#[test]
fn array_arguments_are_checked() {
    let fmu = Fmu::instantiate(flexible_arm::INTERFACE.guid).unwrap();
    fmu.initialize();
    // nvr = 0 with NULL arrays is a valid no-op.
    assert_eq!(fmi2GetReal(fmu.c, null(), 0, null_mut()), OK);
    assert_eq!(fmi2SetReal(fmu.c, null(), 0, null()), OK);
    let checks: [(&str, Call); 6] = [
        ("argument vr", |f, _| {
            fmi2GetReal(f.c, null(), 2, [0.0; 2].as_mut_ptr())
        }),
        ("argument value", |f, _| {
            fmi2GetReal(f.c, [vr::THETA; 2].as_ptr(), 2, null_mut())
        }),
        ("argument value", |f, _| {
            fmi2SetReal(f.c, &vr::TORQUE, 1, null())
        }),
        ("argument FMUstate", |f, _| fmi2GetFMUstate(f.c, null_mut())),
        ("argument size", |f, h| {
            fmi2SerializedFMUstateSize(f.c, h, null_mut())
        }),
        ("argument value", |f, _| {
            fmi2GetRealStatus(f.c, 2, null_mut())
        }),
    ];
    for (what, call) in checks {
        let (fmu, h) = in_state(flexible_arm::INTERFACE.guid, S::StepComplete).unwrap();
        assert_eq!(call(&fmu, h), ERROR, "{what}");
        assert!(
            fmu.last_message().contains(what),
            "{what}: {:?}",
            fmu.messages()
        );
    }
}

#[test]
fn value_references_are_checked_by_existence_type_and_causality() {
    let cases: [(&str, Call); 6] = [
        ("unknown value reference 999", |f, _| {
            fmi2GetReal(f.c, &999, 1, &mut 0.0)
        }),
        ("is an Integer variable, not Real", |f, _| {
            fmi2GetReal(f.c, &vr::MODEL, 1, &mut 0.0)
        }),
        ("is a Real variable, not Integer", |f, _| {
            fmi2GetInteger(f.c, &vr::THETA, 1, &mut 0)
        }),
        ("theta is calculated by the FMU", |f, _| {
            fmi2SetReal(f.c, &vr::THETA, 1, &1.0)
        }),
        ("time is the independent variable", |f, _| {
            fmi2SetReal(f.c, &vr::TIME, 1, &1.0)
        }),
        ("J_h is a fixed parameter", |f, _| {
            fmi2SetReal(f.c, &vr::J_H, 1, &1.0)
        }),
    ];
    for (what, call) in cases {
        let (fmu, h) = in_state(flexible_arm::INTERFACE.guid, S::StepComplete).unwrap();
        assert_eq!(call(&fmu, h), ERROR, "{what}");
        assert!(
            fmu.last_message().contains(what),
            "{what}: {:?}",
            fmu.messages()
        );
    }
    // Calculated parameters of the controller can never be set.
    let fmu = Fmu::instantiate(arm_controller::INTERFACE.guid).unwrap();
    assert_eq!(fmu.set_real(arm_controller::vr::K_PF_1, 1.0), ERROR);
    assert!(fmu
        .last_message()
        .contains("k_pf[1] is calculated by the FMU"));
    // In initialization mode every variable can be read, time and parameters included
    // (libcosim's observers do it): the values are the ones set.
    let (fmu, _) = in_state(flexible_arm::INTERFACE.guid, S::InitializationMode).unwrap();
    let mut x = [f64::NAN; 2];
    assert_eq!(
        fmi2GetReal(fmu.c, [vr::J_H, vr::TIME].as_ptr(), 2, x.as_mut_ptr()),
        OK
    );
    assert_eq!(x, [2.0, 0.0]);
}

#[test]
fn communication_steps_are_checked() {
    let cases: [(f64, f64, &str); 5] = [
        (0.0, 0.0, "communicationStepSize = 0"),
        (0.0, -1e-3, "communicationStepSize = -0.001"),
        (0.0, f64::NAN, "communicationStepSize = NaN"),
        (
            0.5,
            1e-3,
            "currentCommunicationPoint = 0.5 is not the FMU's time 0",
        ),
        (f64::INFINITY, 1e-3, "currentCommunicationPoint = inf"),
    ];
    for (tc, h, what) in cases {
        let (fmu, _) = in_state(flexible_arm::INTERFACE.guid, S::StepComplete).unwrap();
        assert_eq!(fmu.step(tc, h), ERROR, "{what}");
        assert!(
            fmu.last_message().contains(what),
            "{what}: {:?}",
            fmu.messages()
        );
    }
    // Regression: a step whose end overflows, or is lost to round-off.
    for (start, h) in [(1e308, 1e308), (0.5, 1e-300)] {
        let fmu = Fmu::instantiate(flexible_arm::INTERFACE.guid).unwrap();
        assert_eq!(fmu.setup(None, start, None), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
        assert_eq!(fmu.step(start, h), ERROR);
        assert!(
            fmu.last_message()
                .contains("does not end at a finite later time"),
            "{:?}",
            fmu.messages()
        );
    }
    // Round-off in a master's summed time is tolerated; the FMU's time is then the master's.
    let (fmu, _) = in_state(flexible_arm::INTERFACE.guid, S::StepComplete).unwrap();
    assert_eq!(fmu.step(0.0, 0.1), OK);
    assert_eq!(fmu.step(0.1 + 1e-12, 0.1), OK);
    // noSetFMUStatePriorToCurrentPoint either way is accepted.
    assert_eq!(fmi2DoStep(fmu.c, 0.2 + 1e-12, 0.1, 0), OK);
}

#[test]
fn instantiate_refuses_what_it_cannot_serve_and_says_why() {
    let log: Box<Log> = Box::default();
    let cb = callbacks(&log);
    let guid = std::ffi::CString::new(flexible_arm::INTERFACE.guid).unwrap();
    let cases: [(*const c_char, c_int, *const c_char, &str); 4] = [
        (
            null(),
            1,
            guid.as_ptr(),
            "instanceName must be a non-empty string",
        ),
        (
            c"".as_ptr(),
            1,
            guid.as_ptr(),
            "instanceName must be a non-empty string",
        ),
        (
            c"x".as_ptr(),
            2,
            guid.as_ptr(),
            "fmuType = 2 is neither fmi2ModelExchange (0) nor fmi2CoSimulation (1)",
        ),
        (c"x".as_ptr(), 1, null(), "fmuGUID must not be NULL"),
    ];
    for (name, kind, g, why) in cases {
        assert!(fmi2Instantiate(name, kind, g, null(), &*cb, 0, 0).is_null());
        assert!(log.entries().last().unwrap().message.contains(why), "{why}");
    }
    // No callbacks, or no logger: NULL (there is nobody to tell).
    assert!(fmi2Instantiate(c"x".as_ptr(), 1, guid.as_ptr(), null(), null(), 0, 0).is_null());
    let mut no_logger = callbacks(&log);
    no_logger.logger = None;
    assert!(fmi2Instantiate(c"x".as_ptr(), 1, guid.as_ptr(), null(), &*no_logger, 0, 0).is_null());
    // With canNotUseMemoryManagementFunctions = true, NULL allocators are allowed (2.1.5), and
    // the resource location may be NULL (the FMUs have no resources; fmpy's container passes NULL).
    let c = fmi2Instantiate(c"x".as_ptr(), 1, guid.as_ptr(), null(), &*cb, 0, 0);
    assert!(!c.is_null());
    fmi2FreeInstance(c);
}

#[test]
fn log_categories_are_honoured() {
    let fmu = Fmu::instantiate(flexible_arm::INTERFACE.guid).unwrap();
    fmu.initialize();
    // Logging off (the default): a discarded input is not reported.
    assert_eq!(fmu.set_real(vr::TORQUE, f64::NAN), DISCARD);
    assert!(fmu.messages().is_empty(), "{:?}", fmu.messages());
    let discard = c"logStatusDiscard";
    assert_eq!(
        fmi2SetDebugLogging(fmu.c, 1, 1, [discard.as_ptr()].as_ptr()),
        OK
    );
    assert_eq!(fmu.set_real(vr::TORQUE, f64::NAN), DISCARD);
    assert!(fmu
        .last_message()
        .contains("input torque = NaN must be finite"));
    // logCalls traces every call with its status.
    let calls = c"logCalls";
    assert_eq!(
        fmi2SetDebugLogging(fmu.c, 1, 1, [calls.as_ptr()].as_ptr()),
        OK
    );
    assert_eq!(fmu.step(0.0, 1e-3), OK);
    assert_eq!(fmu.last_message(), "fmi2DoStep -> fmi2Ok");
    // Off by name: that category falls silent, the others keep logging.
    assert_eq!(
        fmi2SetDebugLogging(fmu.c, 0, 1, [discard.as_ptr()].as_ptr()),
        OK
    );
    let n = fmu.messages().len();
    assert_eq!(fmu.set_real(vr::TORQUE, f64::NAN), DISCARD);
    assert_eq!(fmu.messages().len(), n + 1, "{:?}", fmu.messages());
    assert_eq!(fmu.last_message(), "fmi2SetReal -> fmi2Discard");
    // Off again, by name, and all at once.
    assert_eq!(fmi2SetDebugLogging(fmu.c, 0, 0, null()), OK);
    let n = fmu.messages().len();
    assert_eq!(fmu.step(1e-3, 1e-3), OK);
    assert_eq!(fmu.messages().len(), n);
    // An unknown category is an error that lists the known ones.
    let bogus = c"logEvents";
    assert_eq!(
        fmi2SetDebugLogging(fmu.c, 1, 1, [bogus.as_ptr()].as_ptr()),
        ERROR
    );
    assert!(fmu
        .last_message()
        .contains("unknown log category \"logEvents\""));
    assert!(fmu
        .last_message()
        .contains("logStatusWarning, logStatusDiscard"));
    // loggingOn at instantiation switches every category on.
    let log: Box<Log> = Box::default();
    let cb = callbacks(&log);
    let guid = std::ffi::CString::new(flexible_arm::INTERFACE.guid).unwrap();
    let c = fmi2Instantiate(c"on".as_ptr(), 1, guid.as_ptr(), null(), &*cb, 0, 1);
    assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
    assert_eq!(
        log.entries().last().unwrap().message,
        "fmi2SetupExperiment -> fmi2Ok"
    );
    fmi2FreeInstance(c);
}

/// A divergent integration stops with fmi2Discard; fmi2GetRealStatus(fmi2LastSuccessfulTime)
/// says where, and the state stays finite.
#[test]
fn a_numerical_fault_is_a_discard_with_the_last_successful_time() {
    let fmu = Fmu::instantiate(flexible_arm::INTERFACE.guid).unwrap();
    fmu.initialize();
    assert_eq!(fmu.set_real(vr::TORQUE, 1.0), OK);
    assert_eq!(fmu.step(0.0, 0.5), OK);
    assert_eq!(fmu.set_real(vr::TORQUE, 1e308), OK);
    assert_eq!(fmu.step(0.5, 0.5), DISCARD);
    let mut last = f64::NAN;
    assert_eq!(fmi2GetRealStatus(fmu.c, 2, &mut last), OK);
    assert!((0.5..1.0).contains(&last), "{last}");
    // The slave cannot go on from a failed step (4.2.4: StepFailed), and says so.
    let mut terminated = 0;
    assert_eq!(fmi2GetBooleanStatus(fmu.c, 3, &mut terminated), OK);
    assert_eq!(terminated, 1);
    let state = fmu.reals(&flexible_arm::STATES);
    assert!(state.iter().all(|v| v.is_finite()), "{state:?}");
    // From StepFailed: terminate, or restore a state and go on.
    assert_eq!(fmi2Terminate(fmu.c), OK);
}

#[test]
fn eight_instances_in_eight_threads_match_serial_runs() {
    let run = |k: usize| {
        let plant = k.is_multiple_of(2);
        let guid = if plant {
            flexible_arm::INTERFACE.guid
        } else {
            arm_controller::INTERFACE.guid
        };
        let fmu = Fmu::instantiate(guid).unwrap();
        fmu.initialize();
        let (input, output) = if plant {
            (vr::TORQUE, vr::DELTA_1)
        } else {
            (arm_controller::vr::THETA, arm_controller::vr::TORQUE)
        };
        let mut out = Vec::new();
        for i in 0..2000 {
            assert_eq!(
                fmu.set_real(input, (k as f64 + 1.0) * (i as f64 * 1e-3).sin()),
                OK
            );
            assert_eq!(fmu.step(i as f64 * 1e-3, 1e-3), OK);
            out.push(fmu.get_real(output).to_bits());
        }
        out
    };
    let serial: Vec<Vec<u64>> = (0..8).map(run).collect();
    let parallel: Vec<Vec<u64>> = (0..8)
        .map(|k| std::thread::spawn(move || run(k)))
        .collect::<Vec<_>>()
        .into_iter()
        .map(|t| t.join().unwrap())
        .collect();
    assert_eq!(serial, parallel);
}
