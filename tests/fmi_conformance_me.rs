//! FMI 2.0 conformance of the Model Exchange interface, table-driven: every function in every
//! state of the state machine of section 3.2.3, against the table transcribed here on its own
//! (columns Instantiated, InitializationMode, EventMode, ContinuousTimeMode, Terminated, Error,
//! Fatal; the numbered cells hold for the variables used).

use flexarm_fmu::interface::{arm_controller, flexible_arm};
use flexarm_fmu::test_kit::fmi2::*;
use libc::{c_char, c_int, c_void};
use std::ptr::{null, null_mut};

#[derive(Debug, Clone, Copy, PartialEq)]
enum S {
    Instantiated,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
    Error,
    Fatal,
}

const STATES: [S; 7] = [
    S::Instantiated,
    S::InitializationMode,
    S::EventMode,
    S::ContinuousTimeMode,
    S::Terminated,
    S::Error,
    S::Fatal,
];

/// An ME instance brought into state `s`, and an FMU state handle made before.
fn in_state(guid: &str, s: S) -> Option<(Fmu, *mut c_void)> {
    let fmu = Fmu::instantiate_me(guid).unwrap();
    let mut handle = null_mut();
    assert_eq!(fmi2GetFMUstate(fmu.c, &mut handle), OK);
    match s {
        S::Instantiated => assert_eq!(fmu.setup(None, 0.0, None), OK),
        S::InitializationMode => {
            assert_eq!(fmu.setup(None, 0.0, None), OK);
            assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        }
        S::EventMode => fmu.initialize(),
        S::ContinuousTimeMode => fmu.start_continuous_time(),
        S::Terminated => {
            fmu.initialize();
            assert_eq!(fmi2Terminate(fmu.c), OK);
        }
        S::Error => assert_eq!(fmu.set_real(output(guid), 1.0), ERROR),
        S::Fatal => {
            if !fmu.make_fatal() {
                return None;
            }
        }
    }
    Some((fmu, handle))
}

fn output(guid: &str) -> u32 {
    if guid == flexible_arm::INTERFACE.guid {
        flexible_arm::vr::THETA
    } else {
        arm_controller::vr::TORQUE
    }
}

fn input(guid: &str) -> u32 {
    if guid == flexible_arm::INTERFACE.guid {
        flexible_arm::vr::TORQUE
    } else {
        arm_controller::vr::THETA
    }
}

type Call = fn(&Fmu, *mut c_void, &'static str) -> c_int;

fn nx(guid: &str) -> usize {
    if guid == flexible_arm::INTERFACE.guid {
        flexible_arm::STATES.len()
    } else {
        arm_controller::STATES.len()
    }
}

/// Each function with valid arguments, and the table's row for it.
fn calls() -> Vec<(&'static str, &'static str, Call)> {
    vec![
        ("fmi2SetDebugLogging", "xxxxxx.", |f, _, _| {
            fmi2SetDebugLogging(f.c, 1, 0, null())
        }),
        ("fmi2SetupExperiment", "x......", |f, _, _| {
            f.setup(None, 0.0, None)
        }),
        ("fmi2EnterInitializationMode", "x......", |f, _, _| {
            fmi2EnterInitializationMode(f.c)
        }),
        ("fmi2ExitInitializationMode", ".x.....", |f, _, _| {
            fmi2ExitInitializationMode(f.c)
        }),
        ("fmi2Terminate", "..xx...", |f, _, _| fmi2Terminate(f.c)),
        ("fmi2Reset", "xxxxxx.", |f, _, _| fmi2Reset(f.c)),
        ("fmi2GetReal", ".xxxxx.", |f, _, g| {
            fmi2GetReal(f.c, &output(g), 1, &mut 0.0)
        }),
        ("fmi2GetInteger", ".xxxxx.", |f, _, _| {
            fmi2GetInteger(f.c, null(), 0, null_mut())
        }),
        ("fmi2GetBoolean", ".xxxxx.", |f, _, _| {
            fmi2GetBoolean(f.c, null(), 0, null_mut())
        }),
        ("fmi2GetString", ".xxxxx.", |f, _, _| {
            fmi2GetString(f.c, null(), 0, null_mut())
        }),
        // Cells 1, 3, 4, 5 for a continuous input (Instantiated: see fmi_conformance.rs).
        ("fmi2SetReal", "xxxx...", |f, _, g| {
            fmi2SetReal(f.c, &input(g), 1, &0.5)
        }),
        ("fmi2SetInteger", "xxx....", |f, _, _| {
            fmi2SetInteger(f.c, null(), 0, null())
        }),
        ("fmi2SetBoolean", "xxx....", |f, _, _| {
            fmi2SetBoolean(f.c, null(), 0, null())
        }),
        ("fmi2SetString", "xxx....", |f, _, _| {
            fmi2SetString(f.c, null(), 0, null())
        }),
        ("fmi2GetFMUstate", "xxxxxx.", |f, _, _| {
            fmi2GetFMUstate(f.c, &mut null_mut())
        }),
        ("fmi2SetFMUstate", "xxxxxx.", |f, h, _| {
            fmi2SetFMUstate(f.c, h)
        }),
        ("fmi2FreeFMUstate", "xxxxxx.", |f, h, _| {
            fmi2FreeFMUstate(f.c, &mut { h })
        }),
        ("fmi2SerializedFMUstateSize", "xxxxxx.", |f, h, _| {
            fmi2SerializedFMUstateSize(f.c, h, &mut 0)
        }),
        ("fmi2SerializeFMUstate", "xxxxxx.", |f, h, _| {
            let mut buf = vec![0 as c_char; 4096];
            fmi2SerializeFMUstate(f.c, h, buf.as_mut_ptr(), buf.len())
        }),
        ("fmi2DeSerializeFMUstate", "xxxxxx.", |f, _, _| {
            fmi2DeSerializeFMUstate(f.c, [0 as c_char; 16].as_ptr(), 16, &mut null_mut())
        }),
        ("fmi2GetDirectionalDerivative", ".xxxxx.", |f, _, _| {
            fmi2GetDirectionalDerivative(f.c, null(), 0, null(), 0, null(), null_mut())
        }),
        ("fmi2EnterEventMode", "..xx...", |f, _, _| {
            fmi2EnterEventMode(f.c)
        }),
        ("fmi2NewDiscreteStates", "..x....", |f, _, _| {
            fmi2NewDiscreteStates(f.c, &mut Fmi2EventInfo::default())
        }),
        ("fmi2EnterContinuousTimeMode", "..x....", |f, _, _| {
            fmi2EnterContinuousTimeMode(f.c)
        }),
        ("fmi2CompletedIntegratorStep", "...x...", |f, _, _| {
            fmi2CompletedIntegratorStep(f.c, 1, &mut 0, &mut 0)
        }),
        // Cell 8 (Event Mode) is for pure discrete-time FMUs only.
        ("fmi2SetTime", "...x...", |f, _, _| fmi2SetTime(f.c, 0.0)),
        ("fmi2SetContinuousStates", "...x...", |f, _, g| {
            let x = vec![0.0; nx(g)];
            fmi2SetContinuousStates(f.c, x.as_ptr(), x.len())
        }),
        ("fmi2GetEventIndicators", ".xxxxx.", |f, _, _| {
            fmi2GetEventIndicators(f.c, null_mut(), 0)
        }),
        ("fmi2GetContinuousStates", ".xxxxx.", |f, _, g| {
            let mut x = vec![0.0; nx(g)];
            fmi2GetContinuousStates(f.c, x.as_mut_ptr(), x.len())
        }),
        ("fmi2GetDerivatives", ".xxxxx.", |f, _, g| {
            let mut x = vec![0.0; nx(g)];
            fmi2GetDerivatives(f.c, x.as_mut_ptr(), x.len())
        }),
        ("fmi2GetNominalsOfContinuousStates", "xxxxxx.", |f, _, g| {
            let mut x = vec![0.0; nx(g)];
            fmi2GetNominalsOfContinuousStates(f.c, x.as_mut_ptr(), x.len())
        }),
        // The Co-Simulation functions are never callable on a Model Exchange instance.
        ("fmi2DoStep", ".......", |f, _, _| {
            fmi2DoStep(f.c, 0.0, 1e-3, 0)
        }),
        ("fmi2GetRealStatus", ".......", |f, _, _| {
            fmi2GetRealStatus(f.c, 2, &mut 0.0)
        }),
        ("fmi2SetRealInputDerivatives", ".......", |f, _, _| {
            fmi2SetRealInputDerivatives(f.c, null(), 0, null(), null())
        }),
    ]
}

fn state_name(s: S) -> String {
    format!("{s:?}")
}

#[test]
fn every_model_exchange_function_in_every_state_follows_the_state_machine() {
    let mut checked = 0;
    for guid in [flexible_arm::INTERFACE.guid, arm_controller::INTERFACE.guid] {
        for (name, allowed, call) in calls() {
            for (i, &s) in STATES.iter().enumerate() {
                let Some((fmu, handle)) = in_state(guid, s) else {
                    continue;
                };
                let before = fmu.messages().len();
                let status = call(&fmu, handle, guid);
                let new: Vec<String> = fmu.messages()[before..].to_vec();
                let illegal = new.iter().any(|m| m.contains("illegal call sequence"));
                checked += 1;
                if allowed.as_bytes()[i] == b'x' {
                    assert!(!illegal, "{name} in {s:?} is allowed, but: {new:?}");
                    assert!(status != FATAL, "{name} in {s:?}: {new:?}");
                    continue;
                }
                let expected = if s == S::Fatal { FATAL } else { ERROR };
                assert_eq!(status, expected, "{name} in {s:?} must be refused: {new:?}");
                let cs_only = allowed == ".......";
                let names_it = |m: &String| {
                    m.contains(name)
                        && (m.contains(&state_name(s))
                            || (cs_only && m.contains("a Co-Simulation function")))
                };
                assert!(
                    illegal && new.iter().any(names_it),
                    "{name} in {s:?}: the message must name the rule, function and state: {new:?}"
                );
                if s != S::Fatal {
                    // Now in the Error state; fmi2Reset recovers, as the standard allows.
                    assert_eq!(fmi2EnterEventMode(fmu.c), ERROR);
                    assert!(fmu.last_message().contains("not allowed in state Error"));
                    assert_eq!(fmi2Reset(fmu.c), OK);
                    fmu.start_continuous_time();
                }
            }
        }
    }
    assert!(checked > 400, "{checked} cells");
}

/// A Model Exchange FMU state restores the continuous state and the mode it was taken in, and
/// survives serialization; a Co-Simulation instance refuses it.
#[test]
fn model_exchange_fmu_states_round_trip() {
    use flexible_arm::vr;
    let fmu = Fmu::instantiate_me(flexible_arm::INTERFACE.guid).unwrap();
    fmu.start_continuous_time();
    let x = [0.2, 0.01, -1e-4, 1.5, 0.1, 0.0];
    assert_eq!(fmu.set_states(&x), OK);
    assert_eq!(fmi2SetTime(fmu.c, 0.25), OK);
    let mut h = null_mut();
    assert_eq!(fmi2GetFMUstate(fmu.c, &mut h), OK);
    let mut size = 0;
    assert_eq!(fmi2SerializedFMUstateSize(fmu.c, h, &mut size), OK);
    let mut bytes = vec![0 as c_char; size];
    assert_eq!(
        fmi2SerializeFMUstate(fmu.c, h, bytes.as_mut_ptr(), size),
        OK
    );
    assert_eq!(fmu.set_states(&[0.0; 6]), OK);
    assert_eq!(fmi2SetFMUstate(fmu.c, h), OK);
    assert_eq!(fmu.states(6), x);
    assert_eq!(fmu.get_real(vr::TIME), 0.25);
    // A fresh ME instance reads it back and goes on in Continuous-Time Mode.
    let other = Fmu::instantiate_me(flexible_arm::INTERFACE.guid).unwrap();
    let mut restored = null_mut();
    assert_eq!(
        fmi2DeSerializeFMUstate(other.c, bytes.as_ptr(), size, &mut restored),
        OK
    );
    assert_eq!(fmi2SetFMUstate(other.c, restored), OK);
    assert_eq!(other.states(6), x);
    assert_eq!(other.derivatives(6), fmu.derivatives(6));
    // A Co-Simulation instance cannot be in Continuous-Time Mode.
    let cs = Fmu::instantiate(flexible_arm::INTERFACE.guid).unwrap();
    let mut refused = null_mut();
    assert_eq!(
        fmi2DeSerializeFMUstate(cs.c, bytes.as_ptr(), size, &mut refused),
        ERROR
    );
    assert!(
        cs.last_message().contains("does not fit"),
        "{}",
        cs.last_message()
    );
}
