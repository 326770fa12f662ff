//! FMI 3.0 conformance, table-driven: every function in every state of both interfaces (Model
//! Exchange, Co-Simulation with and without eventModeUsed) against the state tables of the
//! standard (2.3, 3.2, 4.2) written out here, then the per-variable rules, argument checks,
//! n_modes, FMU states and panics.

use flexarm_fmu::fmi3::interface::{Fmi3Interface, ALL, ARM_CONTROLLER_FMI3, FLEXIBLE_ARM_FMI3};
use flexarm_fmu::test_kit::fmi3::*;
use libc::{c_int, c_void, size_t};
use std::ptr::{null, null_mut};

#[derive(Debug, Clone, Copy, PartialEq)]
enum S {
    Instantiated,
    Configuration,
    Initialization,
    Event,
    ContinuousTime,
    Step,
    Terminated,
    Fatal,
}

fn states(k: Iface) -> &'static [S] {
    use S::*;
    match k {
        Iface::ME => &[
            Instantiated,
            Configuration,
            Initialization,
            Event,
            ContinuousTime,
            Terminated,
            Fatal,
        ],
        Iface::CS => &[
            Instantiated,
            Configuration,
            Initialization,
            Step,
            Terminated,
            Fatal,
        ],
        Iface::CSEvent => &[
            Instantiated,
            Configuration,
            Initialization,
            Event,
            Step,
            Terminated,
            Fatal,
        ],
    }
}

/// The state tables of the standard, as its text states them (not the FMU's own table).
fn allowed(f: &str, k: Iface, s: S) -> bool {
    use S::*;
    let me = k == Iface::ME;
    let cs = !me;
    match f {
        "fmi3SetDebugLogging" | "fmi3Reset" => s != Fatal,
        "fmi3EnterConfigurationMode" | "fmi3EnterInitializationMode" => s == Instantiated,
        "fmi3ExitConfigurationMode" => s == Configuration,
        "fmi3ExitInitializationMode" => s == Initialization,
        "fmi3EnterEventMode" => (me && s == ContinuousTime) || (k == Iface::CSEvent && s == Step),
        "fmi3Terminate" => matches!(s, Event | ContinuousTime | Step),
        f if f.starts_with("fmi3Get") && f.ends_with("VariableDependencies") => {
            !matches!(s, Configuration | Fatal)
        }
        "fmi3GetFMUState"
        | "fmi3SetFMUState"
        | "fmi3FreeFMUState"
        | "fmi3SerializedFMUStateSize"
        | "fmi3SerializeFMUState"
        | "fmi3DeserializeFMUState" => s != Fatal,
        "fmi3GetDirectionalDerivative" | "fmi3GetAdjointDerivative" => {
            matches!(
                s,
                Initialization | Event | ContinuousTime | Step | Terminated
            )
        }
        "fmi3GetClock"
        | "fmi3SetClock"
        | "fmi3GetIntervalDecimal"
        | "fmi3SetShiftDecimal"
        | "fmi3EvaluateDiscreteStates"
        | "fmi3ActivateModelPartition" => false,
        "fmi3UpdateDiscreteStates" => s == Event,
        "fmi3EnterContinuousTimeMode" => me && s == Event,
        "fmi3CompletedIntegratorStep" | "fmi3SetContinuousStates" => me && s == ContinuousTime,
        "fmi3SetTime" => me && matches!(s, Event | ContinuousTime),
        "fmi3GetContinuousStateDerivatives"
        | "fmi3GetEventIndicators"
        | "fmi3GetContinuousStates"
        | "fmi3GetNominalsOfContinuousStates" => {
            me && matches!(s, Initialization | Event | ContinuousTime | Terminated)
        }
        "fmi3GetNumberOfEventIndicators" | "fmi3GetNumberOfContinuousStates" => {
            me && !matches!(s, Configuration | Fatal)
        }
        "fmi3EnterStepMode" => cs && s == Event,
        "fmi3GetOutputDerivatives" => cs && matches!(s, Step | Terminated),
        "fmi3DoStep" => cs && s == Step,
        f if f.starts_with("fmi3Get") => s != Fatal,
        f if f.starts_with("fmi3Set") => !matches!(s, Terminated | Fatal),
        other => panic!("no table row for {other}"),
    }
}

/// An instance in state `s`, with an FMU state (and its serialized bytes) made in Instantiated.
struct Setup {
    fmu: Fmu3,
    handle: *mut c_void,
    bytes: Vec<u8>,
    /// Before fmi3ExitInitializationMode: the dependencies given are the initial ones.
    initial: bool,
}

fn in_state(iface: &'static Fmi3Interface, k: Iface, s: S) -> Setup {
    let fmu = Fmu3::new(iface, k);
    let mut handle = null_mut();
    let mut size: size_t = 0;
    {
        assert_eq!(x::fmi3GetFMUState(fmu.c, &mut handle), OK);
        assert_eq!(x::fmi3SerializedFMUStateSize(fmu.c, handle, &mut size), OK);
    }
    let mut bytes = vec![0u8; size];
    assert_eq!(
        x::fmi3SerializeFMUState(fmu.c, handle, bytes.as_mut_ptr(), size),
        OK
    );
    match s {
        S::Instantiated => {}
        S::Configuration => assert_eq!(x::fmi3EnterConfigurationMode(fmu.c), OK),
        S::Initialization => assert_eq!(fmu.enter_init(), OK),
        S::Event => fmu.initialize(),
        S::ContinuousTime => {
            fmu.initialize();
            assert_eq!(x::fmi3EnterContinuousTimeMode(fmu.c), OK);
        }
        S::Step => {
            fmu.initialize();
            if k == Iface::CSEvent {
                assert_eq!(x::fmi3EnterStepMode(fmu.c), OK);
            }
        }
        S::Terminated => {
            fmu.initialize();
            assert_eq!(x::fmi3Terminate(fmu.c), OK);
        }
        S::Fatal => {
            x::flexarm_fmi3_test_panic_on_next_call(fmu.c);
            assert_eq!(x::fmi3SetDebugLogging(fmu.c, 1, 0, null()), FATAL);
        }
    }
    let initial = matches!(s, S::Instantiated | S::Configuration | S::Initialization);
    Setup {
        fmu,
        handle,
        bytes,
        initial,
    }
}

type Call = fn(&Setup) -> c_int;

fn plant(s: &Setup) -> bool {
    s.fmu.iface.model_identifier == "FlexibleArm"
}

/// Every function that takes an instance, called with arguments valid in the states it is
/// allowed in.
fn calls() -> Vec<(&'static str, Call)> {
    let mut v: Vec<(&'static str, Call)> = vec![
        ("fmi3SetDebugLogging", |s| {
            x::fmi3SetDebugLogging(s.fmu.c, 1, 0, null())
        }),
        ("fmi3EnterConfigurationMode", |s| {
            x::fmi3EnterConfigurationMode(s.fmu.c)
        }),
        ("fmi3ExitConfigurationMode", |s| {
            x::fmi3ExitConfigurationMode(s.fmu.c)
        }),
        ("fmi3EnterInitializationMode", |s| s.fmu.enter_init()),
        ("fmi3ExitInitializationMode", |s| {
            x::fmi3ExitInitializationMode(s.fmu.c)
        }),
        ("fmi3EnterEventMode", |s| x::fmi3EnterEventMode(s.fmu.c)),
        ("fmi3Terminate", |s| x::fmi3Terminate(s.fmu.c)),
        ("fmi3Reset", |s| x::fmi3Reset(s.fmu.c)),
        ("fmi3GetFloat32", |s| {
            x::fmi3GetFloat32(s.fmu.c, null(), 0, null_mut(), 0)
        }),
        ("fmi3GetFloat64", |s| {
            x::fmi3GetFloat64(s.fmu.c, null(), 0, null_mut(), 0)
        }),
        ("fmi3GetInt8", |s| {
            x::fmi3GetInt8(s.fmu.c, null(), 0, null_mut(), 0)
        }),
        ("fmi3GetUInt8", |s| {
            x::fmi3GetUInt8(s.fmu.c, null(), 0, null_mut(), 0)
        }),
        ("fmi3GetInt16", |s| {
            x::fmi3GetInt16(s.fmu.c, null(), 0, null_mut(), 0)
        }),
        ("fmi3GetUInt16", |s| {
            x::fmi3GetUInt16(s.fmu.c, null(), 0, null_mut(), 0)
        }),
        ("fmi3GetInt32", |s| {
            x::fmi3GetInt32(s.fmu.c, null(), 0, null_mut(), 0)
        }),
        ("fmi3GetUInt32", |s| {
            x::fmi3GetUInt32(s.fmu.c, null(), 0, null_mut(), 0)
        }),
        ("fmi3GetInt64", |s| {
            x::fmi3GetInt64(s.fmu.c, null(), 0, null_mut(), 0)
        }),
        ("fmi3GetUInt64", |s| {
            x::fmi3GetUInt64(s.fmu.c, null(), 0, null_mut(), 0)
        }),
        ("fmi3GetBoolean", |s| {
            x::fmi3GetBoolean(s.fmu.c, null(), 0, null_mut(), 0)
        }),
        ("fmi3GetString", |s| {
            x::fmi3GetString(s.fmu.c, null(), 0, null_mut(), 0)
        }),
        ("fmi3GetBinary", |s| {
            x::fmi3GetBinary(s.fmu.c, null(), 0, null_mut(), null_mut(), 0)
        }),
        ("fmi3SetFloat32", |s| {
            x::fmi3SetFloat32(s.fmu.c, null(), 0, null(), 0)
        }),
        ("fmi3SetFloat64", |s| {
            x::fmi3SetFloat64(s.fmu.c, null(), 0, null(), 0)
        }),
        ("fmi3SetInt8", |s| {
            x::fmi3SetInt8(s.fmu.c, null(), 0, null(), 0)
        }),
        ("fmi3SetUInt8", |s| {
            x::fmi3SetUInt8(s.fmu.c, null(), 0, null(), 0)
        }),
        ("fmi3SetInt16", |s| {
            x::fmi3SetInt16(s.fmu.c, null(), 0, null(), 0)
        }),
        ("fmi3SetUInt16", |s| {
            x::fmi3SetUInt16(s.fmu.c, null(), 0, null(), 0)
        }),
        ("fmi3SetInt32", |s| {
            x::fmi3SetInt32(s.fmu.c, null(), 0, null(), 0)
        }),
        ("fmi3SetUInt32", |s| {
            x::fmi3SetUInt32(s.fmu.c, null(), 0, null(), 0)
        }),
        ("fmi3SetInt64", |s| {
            x::fmi3SetInt64(s.fmu.c, null(), 0, null(), 0)
        }),
        ("fmi3SetUInt64", |s| {
            x::fmi3SetUInt64(s.fmu.c, null(), 0, null(), 0)
        }),
        ("fmi3SetBoolean", |s| {
            x::fmi3SetBoolean(s.fmu.c, null(), 0, null(), 0)
        }),
        ("fmi3SetString", |s| {
            x::fmi3SetString(s.fmu.c, null(), 0, null(), 0)
        }),
        ("fmi3SetBinary", |s| {
            x::fmi3SetBinary(s.fmu.c, null(), 0, null(), null(), 0)
        }),
        ("fmi3GetNumberOfVariableDependencies", |s| {
            let mut n = 0;
            let dependent = if plant(s) {
                s.fmu.vr("theta")
            } else {
                s.fmu.vr("torque")
            };
            x::fmi3GetNumberOfVariableDependencies(s.fmu.c, dependent, &mut n)
        }),
        ("fmi3GetVariableDependencies", |s| {
            // theta depends on itself after initialization and on theta_start before; the
            // controller's torque on every input element (5 + 2 N) after, and on 29 knowns
            // before (tests/fmi3_initial_unknowns.rs checks the rows).
            let (dependent, n) = match (plant(s), s.initial) {
                (true, _) => (s.fmu.vr("theta"), 1),
                (false, false) => (s.fmu.vr("torque"), 9),
                (false, true) => (s.fmu.vr("torque"), 29),
            };
            let (mut a, mut b, mut c, mut d) = (vec![0; n], vec![0; n], vec![0; n], vec![0; n]);
            x::fmi3GetVariableDependencies(
                s.fmu.c,
                dependent,
                a.as_mut_ptr(),
                b.as_mut_ptr(),
                c.as_mut_ptr(),
                d.as_mut_ptr(),
                n,
            )
        }),
        ("fmi3GetFMUState", |s| {
            let mut h = null_mut();
            x::fmi3GetFMUState(s.fmu.c, &mut h)
        }),
        ("fmi3SetFMUState", |s| x::fmi3SetFMUState(s.fmu.c, s.handle)),
        ("fmi3FreeFMUState", |s| {
            let mut h = s.handle;
            x::fmi3FreeFMUState(s.fmu.c, &mut h)
        }),
        ("fmi3SerializedFMUStateSize", |s| {
            let mut n = 0;
            x::fmi3SerializedFMUStateSize(s.fmu.c, s.handle, &mut n)
        }),
        ("fmi3SerializeFMUState", |s| {
            let mut buf = vec![0u8; s.bytes.len()];
            x::fmi3SerializeFMUState(s.fmu.c, s.handle, buf.as_mut_ptr(), buf.len())
        }),
        ("fmi3DeserializeFMUState", |s| {
            let mut h = null_mut();
            x::fmi3DeserializeFMUState(s.fmu.c, s.bytes.as_ptr(), s.bytes.len(), &mut h)
        }),
        ("fmi3GetDirectionalDerivative", |s| derivative(s, false)),
        ("fmi3GetAdjointDerivative", |s| derivative(s, true)),
        ("fmi3GetClock", |s| {
            x::fmi3GetClock(s.fmu.c, null(), 0, null_mut())
        }),
        ("fmi3SetClock", |s| {
            x::fmi3SetClock(s.fmu.c, null(), 0, null())
        }),
        ("fmi3GetIntervalDecimal", |s| {
            x::fmi3GetIntervalDecimal(s.fmu.c, null(), 0, null_mut(), null_mut())
        }),
        ("fmi3SetShiftDecimal", |s| {
            x::fmi3SetShiftDecimal(s.fmu.c, null(), 0, null())
        }),
        ("fmi3EvaluateDiscreteStates", |s| {
            x::fmi3EvaluateDiscreteStates(s.fmu.c)
        }),
        ("fmi3ActivateModelPartition", |s| {
            x::fmi3ActivateModelPartition(s.fmu.c, 0, 0.0)
        }),
        ("fmi3UpdateDiscreteStates", |s| {
            let (mut a, mut b, mut c, mut d, mut e, mut t) = (0, 0, 0, 0, 0, 0.0);
            x::fmi3UpdateDiscreteStates(s.fmu.c, &mut a, &mut b, &mut c, &mut d, &mut e, &mut t)
        }),
        ("fmi3EnterContinuousTimeMode", |s| {
            x::fmi3EnterContinuousTimeMode(s.fmu.c)
        }),
        ("fmi3CompletedIntegratorStep", |s| {
            let (mut a, mut b) = (0, 0);
            x::fmi3CompletedIntegratorStep(s.fmu.c, 1, &mut a, &mut b)
        }),
        ("fmi3SetTime", |s| x::fmi3SetTime(s.fmu.c, 0.0)),
        ("fmi3SetContinuousStates", |s| {
            let x0 = vec![0.0; nx(s)];
            x::fmi3SetContinuousStates(s.fmu.c, x0.as_ptr(), x0.len())
        }),
        ("fmi3GetContinuousStateDerivatives", |s| {
            let mut out = vec![0.0; nx(s)];
            x::fmi3GetContinuousStateDerivatives(s.fmu.c, out.as_mut_ptr(), out.len())
        }),
        ("fmi3GetEventIndicators", |s| {
            x::fmi3GetEventIndicators(s.fmu.c, null_mut(), 0)
        }),
        ("fmi3GetContinuousStates", |s| {
            let mut out = vec![0.0; nx(s)];
            x::fmi3GetContinuousStates(s.fmu.c, out.as_mut_ptr(), out.len())
        }),
        ("fmi3GetNominalsOfContinuousStates", |s| {
            let mut out = vec![0.0; nx(s)];
            x::fmi3GetNominalsOfContinuousStates(s.fmu.c, out.as_mut_ptr(), out.len())
        }),
        ("fmi3GetNumberOfEventIndicators", |s| {
            let mut n = 0;
            x::fmi3GetNumberOfEventIndicators(s.fmu.c, &mut n)
        }),
        ("fmi3GetNumberOfContinuousStates", |s| {
            let mut n = 0;
            x::fmi3GetNumberOfContinuousStates(s.fmu.c, &mut n)
        }),
        ("fmi3EnterStepMode", |s| x::fmi3EnterStepMode(s.fmu.c)),
        ("fmi3GetOutputDerivatives", |s| {
            x::fmi3GetOutputDerivatives(s.fmu.c, null(), 0, null(), null_mut(), 0)
        }),
        ("fmi3DoStep", |s| s.fmu.step(0.0, 1e-3)),
    ];
    v.shrink_to_fit();
    v
}

/// The default n_modes = 2: the plant has 2 + 2 N states, the controller none.
fn nx(s: &Setup) -> usize {
    if plant(s) {
        6
    } else {
        0
    }
}

fn derivative(s: &Setup, adjoint: bool) -> c_int {
    let (u, k) = if plant(s) {
        (s.fmu.vr("der(theta_dot)"), s.fmu.vr("torque"))
    } else {
        (s.fmu.vr("torque"), s.fmu.vr("theta"))
    };
    let (seed, mut out) = ([1.0], [0.0]);
    match adjoint {
        false => x::fmi3GetDirectionalDerivative(
            s.fmu.c,
            &u,
            1,
            &k,
            1,
            seed.as_ptr(),
            1,
            out.as_mut_ptr(),
            1,
        ),
        true => x::fmi3GetAdjointDerivative(
            s.fmu.c,
            &u,
            1,
            &k,
            1,
            seed.as_ptr(),
            1,
            out.as_mut_ptr(),
            1,
        ),
    }
}

#[test]
fn every_function_in_every_state_of_both_interfaces_has_the_standards_status() {
    let mut checked = 0;
    for iface in ALL {
        for k in [Iface::ME, Iface::CS, Iface::CSEvent] {
            for &s in states(k) {
                for (name, call) in calls() {
                    let setup = in_state(iface, k, s);
                    let status = call(&setup);
                    let expected = match (allowed(name, k, s), s) {
                        (_, S::Fatal) => FATAL,
                        (true, _) => OK,
                        (false, _) => ERROR,
                    };
                    assert_eq!(
                        status,
                        expected,
                        "{} {k:?}: {name} in {s:?}: {:?}",
                        iface.model_identifier,
                        setup.fmu.messages()
                    );
                    if expected == ERROR {
                        let m = setup.fmu.last();
                        assert!(m.starts_with(name), "{name} in {s:?}: {m}");
                        assert!(
                            m.contains("illegal call sequence") || m.contains("not provided"),
                            "{name} in {s:?}: {m}"
                        );
                        // 2.3: an fmi3Error in FMU State Settable leads to Terminated: values
                        // can still be read, initialization cannot start again without reset.
                        let mut v = 0.0;
                        let jh = setup.fmu.vr("J_h");
                        assert_eq!(x::fmi3GetFloat64(setup.fmu.c, &jh, 1, &mut v, 1), OK);
                        assert_eq!(v, 2.0);
                        assert_eq!(setup.fmu.enter_init(), ERROR);
                        assert_eq!(x::fmi3Reset(setup.fmu.c), OK);
                        assert_eq!(setup.fmu.enter_init(), OK, "usable again after fmi3Reset");
                    }
                    if s == S::Fatal {
                        assert!(
                            setup.fmu.last().contains("Fatal"),
                            "{name}: {}",
                            setup.fmu.last()
                        );
                    }
                    checked += 1;
                }
            }
        }
    }
    assert_eq!(checked, 2 * 20 * calls().len());
}

#[test]
fn the_refusals_name_the_rule() {
    // Reconfiguration Mode (2.3): fmi3EnterConfigurationMode from Step Mode, Event Mode (Model
    // Exchange and Co-Simulation) and Continuous-Time Mode, where it is not allowed in any
    // case; the FMUs have no tunable structural parameter. The instance stays usable for what
    // Terminated allows, and fmi3Reset brings it back.
    for iface in ALL {
        for (k, to) in [
            (Iface::CS, S::Step),
            (Iface::ME, S::Event),
            (Iface::CSEvent, S::Event),
            (Iface::ME, S::ContinuousTime),
        ] {
            let setup = in_state(iface, k, to);
            let fmu = &setup.fmu;
            assert_eq!(x::fmi3EnterConfigurationMode(fmu.c), ERROR);
            let m = fmu.last();
            assert!(
                m.contains("Reconfiguration Mode must not be entered")
                    && m.contains("no tunable structural parameter (2.3)"),
                "{k:?} {to:?}: {m}"
            );
            if to == S::ContinuousTime {
                assert!(m.contains("entered from Event Mode only"), "{m}");
            }
            let mut n = 0u64;
            assert_eq!(x::fmi3GetUInt64(fmu.c, &iface.n_modes_vr, 1, &mut n, 1), OK);
            assert_eq!(n, 2);
            assert_eq!(x::fmi3Reset(fmu.c), OK);
            assert_eq!(fmu.set_n_modes(5), OK, "{:?}", fmu.messages());
        }
    }
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    fmu.initialize();
    assert_eq!(x::fmi3EnterEventMode(fmu.c), ERROR);
    assert!(fmu.last().contains("eventModeUsed"), "{}", fmu.last());
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    assert_eq!(fmu.step(0.0, 1e-3), ERROR);
    assert!(
        fmu.last()
            .contains("not allowed in Instantiated (allowed in: Step Mode)"),
        "{}",
        fmu.last()
    );
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    let mut n = 0;
    assert_eq!(x::fmi3GetNumberOfContinuousStates(fmu.c, &mut n), ERROR);
    assert!(
        fmu.last().contains("Model Exchange function"),
        "{}",
        fmu.last()
    );
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::ME);
    assert_eq!(x::fmi3GetClock(fmu.c, null(), 0, null_mut()), ERROR);
    assert!(fmu.last().contains("declares no Clock"), "{}", fmu.last());
}

#[test]
fn each_variable_is_settable_exactly_where_the_standard_says() {
    let plant = &FLEXIBLE_ARM_FMI3;
    // (variable, states it may be set in), for CS; Continuous-Time Mode for ME below.
    let cases: [(&str, &[S]); 5] = [
        ("J_h", &[S::Instantiated, S::Initialization]),
        ("a", &[S::Instantiated, S::Initialization]),
        ("torque", &[S::Instantiated, S::Initialization, S::Step]),
        ("theta", &[]),
        ("omega_free", &[]),
    ];
    for (name, ok_states) in cases {
        for &s in states(Iface::CS) {
            if s == S::Fatal {
                continue;
            }
            let setup = in_state(plant, Iface::CS, s);
            let n = if plant.by_name(name).unwrap().pattern.is_some() {
                2
            } else {
                1
            };
            let values = vec![1.5; n];
            let status = setup.fmu.set(name, &values);
            let expected = if ok_states.contains(&s) { OK } else { ERROR };
            if s == S::Terminated && expected == ERROR {
                assert_eq!(status, ERROR);
                continue;
            }
            assert_eq!(
                status,
                expected,
                "{name} in {s:?}: {:?}",
                setup.fmu.messages()
            );
            if expected == ERROR {
                let m = setup.fmu.last();
                assert!(
                    m.contains(name) && m.contains("(2.3") || m.contains("can never be set"),
                    "{m}"
                );
            }
        }
    }
    // Continuous-Time Mode: continuous inputs only.
    let setup = in_state(plant, Iface::ME, S::ContinuousTime);
    assert_eq!(setup.fmu.set("torque", &[0.3]), OK);
    let setup = in_state(plant, Iface::ME, S::ContinuousTime);
    assert_eq!(setup.fmu.set("J_h", &[3.0]), ERROR);
    // The controller's gains are tunable: settable in Step Mode too, and the design follows.
    let setup = in_state(&ARM_CONTROLLER_FMI3, Iface::CS, S::Step);
    let before = setup.fmu.get("k_pf");
    assert_eq!(
        setup.fmu.set("q", &[60.0]),
        OK,
        "{:?}",
        setup.fmu.messages()
    );
    assert_ne!(setup.fmu.get("k_pf"), before);
    // n_modes: Configuration Mode only.
    for &s in states(Iface::CS) {
        if matches!(s, S::Fatal | S::Terminated) {
            continue;
        }
        let setup = in_state(plant, Iface::CS, s);
        let status = x::fmi3SetUInt64(setup.fmu.c, &plant.n_modes_vr, 1, &3, 1);
        let expected = if s == S::Configuration { OK } else { ERROR };
        assert_eq!(status, expected, "n_modes in {s:?}");
        if expected == ERROR {
            assert!(
                setup
                    .fmu
                    .last()
                    .contains("structural parameter: settable only in Configuration Mode"),
                "{}",
                setup.fmu.last()
            );
        }
    }
    // ... and nothing else there.
    let setup = in_state(plant, Iface::CS, S::Configuration);
    assert_eq!(setup.fmu.set("J_h", &[3.0]), ERROR);
    assert!(setup
        .fmu
        .last()
        .contains("Configuration Mode sets only those"));
}

/// fmi3GetOutputDerivatives counts nValues as fmi3GetFloat64 does: with no reference there is
/// no value, and nValues = 1 is an error naming it, not fmi3OK with the value unwritten;
/// any order of a real output is above maxOutputDerivativeOrder = 0.
#[test]
fn output_derivatives_count_the_values_and_have_no_order() {
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    fmu.initialize();
    let mut out = [f64::NAN; 2];
    assert_eq!(
        x::fmi3GetOutputDerivatives(fmu.c, null(), 0, null(), out.as_mut_ptr(), 1),
        ERROR
    );
    assert!(
        fmu.last()
            .contains("nValues = 1, the 0 value references hold 0 values"),
        "{}",
        fmu.last()
    );
    assert_eq!(
        x::fmi3GetOutputDerivatives(fmu.c, null(), 0, null(), out.as_mut_ptr(), 0),
        OK
    );
    let tip = fmu.vr("tip_y");
    assert_eq!(
        x::fmi3GetOutputDerivatives(fmu.c, &tip, 1, &1, out.as_mut_ptr(), 2),
        ERROR
    );
    assert!(fmu.last().contains("nValues = 2"), "{}", fmu.last());
    assert_eq!(
        x::fmi3GetOutputDerivatives(fmu.c, &tip, 1, &1, out.as_mut_ptr(), 1),
        ERROR
    );
    assert!(
        fmu.last().contains("maxOutputDerivativeOrder = 0"),
        "{}",
        fmu.last()
    );
    assert!(out.iter().all(|v| v.is_nan()), "nothing written: {out:?}");
}

/// The types no variable has (String, Binary, Float32, ...) count nValues too: with no
/// reference, nValues = 1 is an error naming it, not fmi3OK with nothing written.
#[test]
fn the_types_without_variables_count_the_values() {
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    let mut strings = [null::<libc::c_char>(); 1];
    assert_eq!(
        x::fmi3GetString(fmu.c, null(), 0, strings.as_mut_ptr(), 1),
        ERROR
    );
    assert!(fmu.last().contains("nValues = 1"), "{}", fmu.last());
    let mut floats = [f32::NAN; 1];
    assert_eq!(
        x::fmi3GetFloat32(fmu.c, null(), 0, floats.as_mut_ptr(), 1),
        ERROR
    );
    let (mut sizes, mut bytes) = ([0usize; 1], [null::<u8>(); 1]);
    assert_eq!(
        x::fmi3GetBinary(fmu.c, null(), 0, sizes.as_mut_ptr(), bytes.as_mut_ptr(), 1),
        ERROR
    );
    let text = c"arm";
    assert_eq!(x::fmi3SetString(fmu.c, null(), 0, &text.as_ptr(), 1), ERROR);
    assert_eq!(
        x::fmi3GetString(fmu.c, null(), 0, strings.as_mut_ptr(), 0),
        OK
    );
    assert!(strings[0].is_null() && floats[0].is_nan() && bytes[0].is_null());
}

#[test]
fn values_are_counted_element_by_element_and_checked_before_any_is_set() {
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    let (jh, a) = (fmu.vr("J_h"), fmu.vr("a"));
    let vrs = [jh, a];
    // J_h and a[2]: three values.
    let mut out = [0.0; 3];
    assert_eq!(
        x::fmi3GetFloat64(fmu.c, vrs.as_ptr(), 2, out.as_mut_ptr(), 3),
        OK
    );
    assert_eq!(out, [2.0, 1.42, 4.11]);
    assert_eq!(
        x::fmi3GetFloat64(fmu.c, vrs.as_ptr(), 2, out.as_mut_ptr(), 2),
        ERROR
    );
    assert!(
        fmu.last()
            .contains("nValues = 2, the 2 value references hold 3 values"),
        "{}",
        fmu.last()
    );
    // A bad element sets nothing.
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    let values = [3.0, 1.5, -1.0];
    assert_eq!(
        x::fmi3SetFloat64(fmu.c, vrs.as_ptr(), 2, values.as_ptr(), 3),
        ERROR
    );
    assert_eq!(x::fmi3Reset(fmu.c), OK);
    assert_eq!(fmu.get("J_h"), [2.0]);
    assert_eq!(fmu.get("a"), [1.42, 4.11]);
    // Unknown references and the wrong type.
    let bad = 12345;
    assert_eq!(
        x::fmi3GetFloat64(fmu.c, &bad, 1, out.as_mut_ptr(), 1),
        ERROR
    );
    assert!(fmu.last().contains("unknown value reference 12345"));
    assert_eq!(x::fmi3Reset(fmu.c), OK);
    let model = fmu.vr("model");
    assert_eq!(
        x::fmi3GetFloat64(fmu.c, &model, 1, out.as_mut_ptr(), 1),
        ERROR
    );
    assert!(
        fmu.last().contains("is a Int32 variable, not Float64"),
        "{}",
        fmu.last()
    );
    assert_eq!(x::fmi3Reset(fmu.c), OK);
    // Int32 options and Boolean options have their FMI 3.0 types.
    let (mut law, mut stiff) = (0i32, 9u8);
    let fmu = Fmu3::new(&ARM_CONTROLLER_FMI3, Iface::CS);
    let (vlaw, vstiff) = (fmu.vr("law"), fmu.vr("geometric_stiffening"));
    {
        assert_eq!(x::fmi3GetInt32(fmu.c, &vlaw, 1, &mut law, 1), OK);
        assert_eq!(x::fmi3GetBoolean(fmu.c, &vstiff, 1, &mut stiff, 1), OK);
        assert_eq!((law, stiff), (2, 0));
        assert_eq!(x::fmi3SetInt32(fmu.c, &vlaw, 1, &3, 1), ERROR);
        assert!(
            fmu.last().contains("law = 3 is not one of its values"),
            "{}",
            fmu.last()
        );
    }
    // Calculated values have no value before Initialization Mode.
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    let w = fmu.vr("omega_free");
    assert_eq!(x::fmi3GetFloat64(fmu.c, &w, 1, out.as_mut_ptr(), 2), ERROR);
    assert!(fmu
        .last()
        .contains("only start values before Initialization Mode"));
}

#[test]
fn n_modes_sizes_the_arrays_the_states_and_keeps_the_scalars() {
    for n in 1..=8u64 {
        let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::ME);
        assert_eq!(fmu.set("J_h", &[3.5]), OK);
        assert_eq!(fmu.set_n_modes(n), OK, "{:?}", fmu.messages());
        assert_eq!(fmu.n_modes(), n as usize);
        assert_eq!(fmu.number_of_states(), 2 + 2 * n as usize);
        let mut ni = 99;
        assert_eq!(x::fmi3GetNumberOfEventIndicators(fmu.c, &mut ni), OK);
        assert_eq!(ni, 0);
        assert_eq!(fmu.get("J_h"), [3.5], "a scalar set before keeps its value");
        // The a_j start values of the N-mode FMI 2.0 variant (the clamped-free roots).
        let a = fmu.get("a");
        assert_eq!(a.len(), n as usize);
        assert_eq!(a[0], 1.42);
        fmu.initialize();
        let clamped = fmu.get("omega_clamped");
        assert!(clamped.windows(2).all(|w| w[0] < w[1]), "{clamped:?}");
        let controller = Fmu3::new(&ARM_CONTROLLER_FMI3, Iface::CS);
        assert_eq!(controller.set_n_modes(n), OK);
        controller.initialize();
        assert_eq!(controller.get("k_pf").len(), n as usize);
        assert_eq!(controller.get("delta").len(), n as usize);
    }
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    {
        assert_eq!(x::fmi3EnterConfigurationMode(fmu.c), OK);
        assert_eq!(
            x::fmi3SetUInt64(fmu.c, &FLEXIBLE_ARM_FMI3.n_modes_vr, 1, &9, 1),
            ERROR
        );
    }
    assert!(
        fmu.last().contains("n_modes = 9 is outside its range 1..8"),
        "{}",
        fmu.last()
    );
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    assert_eq!(fmu.set_n_modes(0), ERROR);
}

#[test]
fn fmu_states_round_trip_across_n_modes_and_refuse_foreign_bytes() {
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    assert_eq!(fmu.set_n_modes(3), OK);
    assert_eq!(fmu.set("torque", &[0.4]), OK);
    fmu.initialize();
    for i in 0..50 {
        assert_eq!(fmu.step(i as f64 * 1e-2, 1e-2), OK);
    }
    let mut h = null_mut();
    let mut size = 0;
    {
        assert_eq!(x::fmi3GetFMUState(fmu.c, &mut h), OK);
        assert_eq!(x::fmi3SerializedFMUStateSize(fmu.c, h, &mut size), OK);
    }
    let mut bytes = vec![0u8; size];
    assert_eq!(
        x::fmi3SerializeFMUState(fmu.c, h, bytes.as_mut_ptr(), size),
        OK
    );
    for i in 50..100 {
        assert_eq!(fmu.step(i as f64 * 1e-2, 1e-2), OK);
    }
    let after = fmu.get("delta");
    // A fresh instance of the default n_modes = 2 takes the 3-mode state whole.
    let other = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    let mut h2 = null_mut();
    {
        assert_eq!(
            x::fmi3DeserializeFMUState(other.c, bytes.as_ptr(), size, &mut h2),
            OK,
            "{:?}",
            other.messages()
        );
        assert_eq!(x::fmi3SetFMUState(other.c, h2), OK);
    }
    assert_eq!(other.n_modes(), 3);
    for i in 50..100 {
        assert_eq!(other.step(i as f64 * 1e-2, 1e-2), OK);
    }
    assert_eq!(
        other.get("delta"),
        after,
        "the same steps from the same state"
    );
    // Corrupted, truncated, of the other FMU: refused, naming why.
    let mut bad = bytes.clone();
    bad[20] ^= 1;
    let mut h3 = null_mut();
    let controller = Fmu3::new(&ARM_CONTROLLER_FMI3, Iface::CS);
    {
        let fresh = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
        assert_eq!(
            x::fmi3DeserializeFMUState(fresh.c, bad.as_ptr(), size, &mut h3),
            ERROR
        );
        assert!(fresh.last().contains("checksum"), "{}", fresh.last());
        let fresh = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
        assert_eq!(
            x::fmi3DeserializeFMUState(fresh.c, bytes.as_ptr(), size - 1, &mut h3),
            ERROR
        );
        assert_eq!(
            x::fmi3DeserializeFMUState(controller.c, bytes.as_ptr(), size, &mut h3),
            ERROR
        );
        assert!(
            controller.last().contains("the state is of the FMU"),
            "{}",
            controller.last()
        );
        // An ME instance cannot take a Co-Simulation Step Mode state.
        let me = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::ME);
        assert_eq!(
            x::fmi3DeserializeFMUState(me.c, bytes.as_ptr(), size, &mut h3),
            ERROR
        );
        assert!(me.last().contains("does not fit"), "{}", me.last());
        let mut freed = h;
        assert_eq!(x::fmi3FreeFMUState(fmu.c, &mut freed), OK);
        assert!(freed.is_null());
        assert_eq!(x::fmi3SetFMUState(fmu.c, h), ERROR);
        assert!(fmu
            .last()
            .contains("was not made by this instance or was freed"));
    }
}

#[test]
fn instantiation_refuses_what_it_cannot_honour() {
    assert!(Fmu3::try_new(
        &FLEXIBLE_ARM_FMI3,
        Iface::CS,
        "{00000000-0000-0000-0000-000000000000}",
        "x"
    )
    .is_none());
    assert!(Fmu3::try_new(
        &FLEXIBLE_ARM_FMI3,
        Iface::CS,
        FLEXIBLE_ARM_FMI3.instantiation_token,
        " "
    )
    .is_none());
    // The FMI 2.0 GUID is not an FMI 3.0 token.
    let guid = flexarm_fmu::interface::flexible_arm::INTERFACE.guid;
    assert!(Fmu3::try_new(&FLEXIBLE_ARM_FMI3, Iface::ME, guid, "x").is_none());
    let log: Box<Log3> = Box::default();
    let env = &*log as *const Log3 as *mut c_void;
    let token = std::ffi::CString::new(FLEXIBLE_ARM_FMI3.instantiation_token).unwrap();
    let vr = 1u32;
    let c = x::fmi3InstantiateCoSimulation(
        c"x".as_ptr(),
        token.as_ptr(),
        null(),
        0,
        1,
        0,
        0,
        &vr,
        1,
        env,
        Some(record),
        None,
    );
    assert!(c.is_null());
    let msg = log.entries().last().unwrap().2.clone();
    assert!(
        msg.contains("requiredIntermediateVariables must be empty"),
        "{msg}"
    );
    let c = x::fmi3InstantiateScheduledExecution(
        c"x".as_ptr(),
        token.as_ptr(),
        null(),
        0,
        1,
        env,
        Some(record),
        None,
        None,
        None,
    );
    assert!(c.is_null());
    // NULL instances: ignored by fmi3FreeInstance, fmi3Error elsewhere.
    {
        x::fmi3FreeInstance(null_mut());
        assert_eq!(x::fmi3Terminate(null_mut()), ERROR);
    }
}

#[test]
fn logging_follows_the_categories_and_is_silent_when_off() {
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    let cats = [c"logStatusError".as_ptr()];
    {
        assert_eq!(x::fmi3SetDebugLogging(fmu.c, 0, 0, null()), OK);
        assert_eq!(x::fmi3SetDebugLogging(fmu.c, 1, 1, cats.as_ptr()), OK);
    }
    let before = fmu.messages().len();
    assert_eq!(fmu.step(0.0, 1e-3), ERROR);
    assert_eq!(fmu.messages().len(), before + 1);
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    assert_eq!(x::fmi3SetDebugLogging(fmu.c, 0, 0, null()), OK);
    assert_eq!(fmu.step(0.0, 1e-3), ERROR);
    assert!(
        fmu.messages().is_empty(),
        "loggingOn = false: no logMessage call at all"
    );
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    let bad = [c"noSuchCategory".as_ptr()];
    assert_eq!(x::fmi3SetDebugLogging(fmu.c, 1, 1, bad.as_ptr()), ERROR);
    assert!(fmu.last().contains("unknown log category"));
}

#[test]
fn a_panic_inside_is_fmi3_fatal_and_only_free_instance_remains() {
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    fmu.initialize();
    {
        x::flexarm_fmi3_test_panic_on_next_call(fmu.c);
        assert_eq!(fmu.step(0.0, 1e-3), FATAL);
        assert!(
            fmu.last().contains("internal error (panic)"),
            "{}",
            fmu.last()
        );
        assert_eq!(x::fmi3Reset(fmu.c), FATAL);
    }
    fmu.free();
}

#[test]
fn a_step_that_stops_short_is_discard_with_the_time_it_reached() {
    let fmu = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    fmu.initialize();
    assert_eq!(fmu.set("torque", &[1e308]), OK);
    let (mut a, mut b, mut c) = (0u8, 0u8, 0u8);
    let mut last = f64::NAN;
    let s = x::fmi3DoStep(fmu.c, 0.0, 1e-3, 0, &mut a, &mut b, &mut c, &mut last);
    assert_eq!(s, DISCARD, "{:?}", fmu.messages());
    assert!((0.0..1e-3).contains(&last), "{last}");
    assert!(fmu.last().contains("stopped at t ="), "{}", fmu.last());
    // Still in Step Mode, at the time reached.
    assert_eq!(fmu.set("torque", &[0.0]), OK);
    assert_eq!(fmu.step(last, 1e-3), OK, "{:?}", fmu.messages());
}

/// The inputs an importer sets every step, in each form a call can take them: one scalar,
/// several scalars, one whole array (of one element too: its model reference is not the
/// array's), scalars and an array together. Each value reaches the model (read back), and every
/// rule still holds: nValues, the variable's type and causality, and a value that is not finite
/// is discarded, named, with the others of the call set.
#[test]
fn inputs_set_in_every_form_reach_the_model_and_keep_their_rules() {
    for n in [1, 3] {
        let fmu = Fmu3::new(&ARM_CONTROLLER_FMI3, Iface::CS);
        assert_eq!(fmu.set_n_modes(n as u64), OK);
        fmu.initialize();
        let set = |vrs: &[u32], values: &[f64]| {
            x::fmi3SetFloat64(
                fmu.c,
                vrs.as_ptr(),
                vrs.len(),
                values.as_ptr(),
                values.len(),
            )
        };
        let (theta, theta_dot) = (fmu.vr("theta"), fmu.vr("theta_dot"));
        let (delta, delta_dot) = (fmu.vr("delta"), fmu.vr("delta_dot"));
        let run = |first: f64| -> Vec<f64> { (0..n).map(|j| first + 1e-3 * j as f64).collect() };
        assert_eq!(set(&[theta], &[0.1]), OK);
        assert_eq!(fmu.get("theta"), [0.1]);
        assert_eq!(set(&[theta, theta_dot], &[0.2, -0.3]), OK);
        assert_eq!(
            (fmu.get("theta"), fmu.get("theta_dot")),
            (vec![0.2], vec![-0.3])
        );
        assert_eq!(set(&[delta], &run(1e-2)), OK);
        assert_eq!(fmu.get("delta"), run(1e-2));
        assert_eq!(set(&[delta_dot], &run(-1e-2)), OK);
        assert_eq!(fmu.get("delta_dot"), run(-1e-2));
        let mixed = [vec![0.4], run(2e-2)].concat();
        assert_eq!(set(&[theta, delta], &mixed), OK);
        assert_eq!((fmu.get("theta"), fmu.get("delta")), (vec![0.4], run(2e-2)));
        // A value that is not finite: discarded, named, the rest of the call set.
        let mut bad = run(3e-2);
        bad[n - 1] = f64::NAN;
        assert_eq!(set(&[delta], &bad), DISCARD);
        let kept = run(2e-2)[n - 1];
        assert!(
            fmu.last().contains(&format!(
                "fmi3SetFloat64: delta: input delta[{n}] = NaN must be finite; kept {kept}"
            )),
            "{}",
            fmu.last()
        );
        let mut now = run(3e-2);
        now[n - 1] = kept;
        assert_eq!(fmu.get("delta"), now);
        assert_eq!(set(&[theta_dot, theta], &[f64::INFINITY, 0.5]), DISCARD);
        assert_eq!(
            (fmu.get("theta"), fmu.get("theta_dot")),
            (vec![0.5], vec![-0.3])
        );
        // nValues: a scalar given two values, an array one too many.
        assert_eq!(set(&[theta], &[0.6, 0.7]), ERROR);
        assert!(
            fmu.last()
                .contains("nValues = 2, the 1 value references hold 1 values"),
            "{}",
            fmu.last()
        );
        let fmu = Fmu3::new(&ARM_CONTROLLER_FMI3, Iface::CS);
        assert_eq!(fmu.set_n_modes(n as u64), OK);
        fmu.initialize();
        let values = vec![1e-3; n + 1];
        assert_eq!(
            x::fmi3SetFloat64(fmu.c, &delta, 1, values.as_ptr(), n + 1),
            ERROR
        );
        assert!(
            fmu.last().contains(&format!(
                "nValues = {}, the 1 value references hold {n} values",
                n + 1
            )),
            "{}",
            fmu.last()
        );
    }
    // An output, and an Int32 variable, are not set through fmi3SetFloat64.
    let plant = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    plant.initialize();
    assert_eq!(plant.set("torque", &[0.3]), OK);
    assert_eq!(plant.get("torque"), [0.3]);
    assert_eq!(plant.set("torque", &[f64::NAN]), DISCARD);
    assert!(
        plant
            .last()
            .contains("input torque = NaN must be finite; kept 0.3"),
        "{}",
        plant.last()
    );
    assert_eq!(plant.get("torque"), [0.3]);
    assert_eq!(plant.set("tip_x", &[0.3]), ERROR);
    assert!(
        plant
            .last()
            .contains("tip_x is calculated by the FMU and can never be set"),
        "{}",
        plant.last()
    );
    let plant = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    plant.initialize();
    let model = plant.vr("model");
    assert_eq!(
        x::fmi3SetFloat64(plant.c, &model, 1, [1.0].as_ptr(), 1),
        ERROR
    );
    assert!(
        plant.last().contains("model (value reference"),
        "{}",
        plant.last()
    );
}
