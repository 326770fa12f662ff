//! Intermediate Update Mode (FMI 3.0 4.2.2) through the C functions, with an importer written
//! here: the callback comes at the end of each accepted internal step of fmi3DoStep, at times in
//! (tc, tc + h] that increase and end on tc + h, with intermediateStepFinished and nothing to get,
//! set or return early for; the closed loop is the same to the bit with and without it; a call
//! into the instance from inside the callback is refused without touching it; and a step refused
//! at a hard limit and taken again never gives an earlier time than one already given.

use flexarm_fmu::fmi3::interface::{Fmi3Interface, ARM_CONTROLLER_FMI3, FLEXIBLE_ARM_FMI3};
use flexarm_fmu::test_kit::fmi3::*;
use libc::c_void;
use std::cell::RefCell;
use std::ffi::CString;
use std::ptr::null;

/// One callback: (intermediateUpdateTime, [setRequested, getAllowed, stepFinished,
/// canReturnEarly]).
type Call = (f64, [u8; 4]);

/// What one thread's callbacks saw, and what the callback does besides recording.
#[derive(Default)]
struct Seen {
    calls: Vec<Call>,
    /// Call into this instance from the callback: 1 fmi3GetFloat64, 2 fmi3FreeInstance.
    reenter: Option<(*mut c_void, u8)>,
    /// The statuses of those calls.
    inner: Vec<i32>,
}

thread_local! {
    static SEEN: RefCell<Seen> = RefCell::new(Seen::default());
}

// The importer's side of a C boundary: it writes through the pointer the FMU passes.
#[allow(unsafe_code)]
extern "C" fn update(
    _env: *mut c_void,
    t: f64,
    set_requested: u8,
    get_allowed: u8,
    finished: u8,
    can_return_early: u8,
    early_return_requested: *mut u8,
    _early_return_time: *mut f64,
) {
    // SAFETY: the FMU passes valid out-pointers.
    unsafe { *early_return_requested = 0 };
    let reenter = SEEN.with(|s| {
        let mut s = s.borrow_mut();
        s.calls
            .push((t, [set_requested, get_allowed, finished, can_return_early]));
        s.reenter
    });
    if let Some((c, what)) = reenter {
        let status = match what {
            1 => {
                let (vr, mut v) = (10u32, 0.0);
                x::fmi3GetFloat64(c, &vr, 1, &mut v, 1)
            }
            _ => {
                x::fmi3FreeInstance(c);
                -1
            }
        };
        SEEN.with(|s| s.borrow_mut().inner.push(status));
    }
}

fn take_calls() -> Vec<Call> {
    SEEN.with(|s| std::mem::take(&mut s.borrow_mut().calls))
}

/// A Co-Simulation instance, with the callback or without.
fn instantiate(iface: &'static Fmi3Interface, with_update: bool) -> Fmu3 {
    let log: Box<Log3> = Box::default();
    let env = &*log as *const Log3 as *mut c_void;
    let name = CString::new("test").unwrap();
    let token = CString::new(iface.instantiation_token).unwrap();
    let c = x::fmi3InstantiateCoSimulation(
        name.as_ptr(),
        token.as_ptr(),
        null(),
        0,
        1,
        0,
        0,
        null(),
        0,
        env,
        Some(record),
        if with_update { Some(update) } else { None },
    );
    assert!(!c.is_null());
    Fmu3 {
        c,
        log,
        iface,
        kind: Iface::CS,
    }
}

/// The closed loop of both FMUs with `n` modes for `steps` steps of h: every output of the plant
/// after every step, and the times each step's callbacks gave.
fn closed_loop(n: u64, with_update: bool, steps: usize) -> (Vec<u64>, Vec<Vec<Call>>) {
    let plant = instantiate(&FLEXIBLE_ARM_FMI3, with_update);
    let controller = instantiate(&ARM_CONTROLLER_FMI3, with_update);
    for fmu in [&plant, &controller] {
        assert_eq!(fmu.set_n_modes(n), OK);
    }
    // The computed-torque law: the composite law's fast part needs a shorter communication step
    // than this test's for 5 modes (the step guidance), and this test is about the callback.
    let law = controller.vr("law");
    assert_eq!(x::fmi3SetInt32(controller.c, &law, 1, &1, 1), OK);
    for fmu in [&plant, &controller] {
        fmu.initialize();
    }
    let names = ["theta", "theta_dot", "delta", "delta_dot"];
    let outputs = [
        "theta",
        "theta_dot",
        "delta",
        "delta_dot",
        "tip_x",
        "tip_y",
        "tip_deflection",
        "tip_velocity",
        "tip_acceleration",
        "hub_reaction_torque",
    ];
    let h = 1e-3;
    let mut bits = Vec::new();
    let mut per_step = Vec::new();
    take_calls();
    for i in 0..steps {
        let t = i as f64 * h;
        for name in names {
            assert_eq!(controller.set(name, &plant.get(name)), OK);
        }
        assert_eq!(plant.set("torque", &controller.get("torque")), OK);
        assert_eq!(controller.step(t, h), OK);
        // The controller has no internal step: no callback.
        assert!(take_calls().is_empty());
        assert_eq!(plant.step(t, h), OK, "{:?}", plant.messages());
        per_step.push(take_calls());
        for name in outputs {
            bits.extend(plant.get(name).iter().map(|v| v.to_bits()));
        }
    }
    plant.free();
    controller.free();
    (bits, per_step)
}

#[test]
fn the_callback_comes_at_each_accepted_internal_step_and_changes_no_bit() {
    for n in [1, 2, 5] {
        let steps = 500;
        let (with, calls) = closed_loop(n, true, steps);
        let (without, none) = closed_loop(n, false, steps);
        assert_eq!(with, without, "n_modes = {n}: the same bits");
        assert!(none.iter().all(|c| c.is_empty()));
        let h = 1e-3;
        let mut total = 0;
        let mut last = f64::NEG_INFINITY;
        for (i, step) in calls.iter().enumerate() {
            let t = i as f64 * h;
            assert!(!step.is_empty(), "n_modes = {n}: step {i} gave no callback");
            for &(time, flags) in step {
                assert!(time > t && time <= t + h, "{time} in ({t}, {}]", t + h);
                assert!(time > last, "increasing: {time} after {last}");
                assert_eq!(flags, [0, 0, 1, 0], "set, get, finished, canReturnEarly");
                last = time;
            }
            assert_eq!(step.last().unwrap().0, t + h, "the last on tc + h");
            total += step.len();
        }
        assert!(total >= steps);
    }
    // One long step: many internal steps, so many callbacks (the callback follows the
    // integrator, not the communication points).
    let plant = instantiate(&FLEXIBLE_ARM_FMI3, true);
    plant.initialize();
    assert_eq!(plant.set("torque", &[0.5]), OK);
    take_calls();
    assert_eq!(plant.step(0.0, 0.5), OK);
    let calls = take_calls();
    assert!(calls.len() > 10, "{} callbacks", calls.len());
    assert!(calls.windows(2).all(|w| w[0].0 < w[1].0));
    assert!(calls[0].0 > 0.0);
    assert_eq!(calls.last().unwrap().0, 0.5);
    plant.free();
}

#[test]
fn a_call_into_the_instance_from_the_callback_is_refused_and_the_step_fails() {
    for what in [1u8, 2] {
        let plant = instantiate(&FLEXIBLE_ARM_FMI3, true);
        plant.initialize();
        SEEN.with(|s| {
            let mut s = s.borrow_mut();
            s.reenter = Some((plant.c, what));
            s.inner.clear();
        });
        let status = plant.step(0.0, 1e-2);
        SEEN.with(|s| s.borrow_mut().reenter = None);
        let inner = SEEN.with(|s| std::mem::take(&mut s.borrow_mut().inner));
        assert!(!inner.is_empty());
        if what == 1 {
            assert!(inner.iter().all(|&s| s == ERROR), "{inner:?}");
        }
        assert_eq!(status, ERROR);
        let name = if what == 1 {
            "fmi3GetFloat64"
        } else {
            "fmi3FreeInstance"
        };
        let m = plant.last();
        assert!(
            m.starts_with("fmi3DoStep: ")
                && m.contains(&format!(
                    "{name} was called on this instance from inside a callback"
                ))
                && m.contains("4.2.2"),
            "{m}"
        );
        // The instance lives (fmi3FreeInstance did not free it) and is in Terminated (2.3):
        // values can be read, no step taken.
        assert_eq!(plant.get("theta").len(), 1);
        assert_eq!(plant.step(1e-2, 1e-2), ERROR);
        take_calls();
        plant.free();
    }
}

#[test]
fn a_refused_step_taken_again_gives_no_earlier_time() {
    let plant = instantiate(&FLEXIBLE_ARM_FMI3, true);
    let limit = plant.vr("tip_deflection_limit");
    assert_eq!(x::fmi3SetFloat64(plant.c, &limit, 1, &2e-3, 1), OK);
    plant.initialize();
    assert_eq!(plant.set("torque", &[3.0]), OK);
    let h = 0.05;
    let mut t = 0.0;
    let mut given = f64::NEG_INFINITY;
    let mut refused_at = None;
    while refused_at.is_none() && t < 2.0 {
        let s = plant.step(t, h);
        for (time, _) in take_calls() {
            assert!(time > given);
            given = time;
        }
        match s {
            OK => t += h,
            DISCARD => refused_at = Some(t),
            other => panic!("{other}: {:?}", plant.messages()),
        }
    }
    let tc = refused_at.expect("the step past the limit is refused");
    // Callbacks went up to tc + h during the refused step: the FMU stayed at tc.
    assert_eq!(given, tc + h);
    // Taken again in a shorter step that ends before the times already given: no callback.
    let _ = plant.step(tc, h / 4.0);
    assert!(take_calls().is_empty(), "no time at or before {given}");
    plant.free();
}
