//! No heap allocation inside fmi2DoStep, fmi2SetReal and fmi2GetReal after initialization (and
//! fmi3DoStep, fmi3SetFloat64, fmi3GetFloat64, the FMI 3.0 Model Exchange calls and the forward
//! and adjoint derivatives): a counting global allocator (this test binary's own) counts what
//! the calling thread allocates while a closed loop of both FMUs runs through the exported
//! functions, and while the safe controller core evaluates its laws and gradient with every
//! plant option, for up to 8 modes.

use flexarm_fmu::test_kit::vrs::{CONTROLLER_MEASURED, MEASURED_FMI3, PLANT_MEASURED};
use flexarm_fmu::test_kit::{fmi2, fmi3};

use flexarm_fmu::arm::{ArmMatrices, ArmParams, PhysicsOptions};
use flexarm_fmu::control::composite::{split_inputs, CompositeDesign, ControlParams};
use flexarm_fmu::interface::{arm_controller, flexible_arm};
use fmi2::{fmi2DoStep, fmi2EnterInitializationMode, fmi2GetReal, fmi2SetReal};
use fmi2::{Fmu, OK};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    /// Allocations (alloc, alloc_zeroed, realloc) made by this thread while counting is on.
    static COUNT: Cell<Option<u64>> = const { Cell::new(None) };
}

fn note() {
    // try_with: the allocator also runs while thread-locals are torn down.
    let _ = COUNT.try_with(|c| {
        if let Some(n) = c.get() {
            c.set(Some(n + 1));
        }
    });
}

// A counting allocator is the one way to see allocations; it forwards to the system's.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        System.alloc_zeroed(layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        System.realloc(ptr, layout, new_size)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Allocations `f` makes on this thread.
fn allocations(f: impl FnOnce()) -> u64 {
    COUNT.with(|c| c.set(Some(0)));
    f();
    COUNT.with(|c| c.replace(None)).unwrap()
}

#[test]
fn the_counter_sees_an_allocation() {
    assert!(allocations(|| drop(std::hint::black_box(vec![1u8; 16]))) >= 1);
}

/// Every other Real the plant computes, read one at a time as well.
const PLANT_OTHER: [u32; 6] = [
    flexible_arm::vr::TIP_X,
    flexible_arm::vr::TIP_Y,
    flexible_arm::vr::TIP_DEFLECTION,
    flexible_arm::vr::ENERGY,
    flexible_arm::vr::ANGULAR_MOMENTUM,
    flexible_arm::vr::TORQUE,
];
const CONTROLLER_OUT: [u32; 3] = [
    arm_controller::vr::TORQUE,
    arm_controller::vr::TORQUE_SLOW,
    arm_controller::vr::TORQUE_FAST,
];

fn closed_loop_allocations(j_h: f64, law: i32, h: f64, steps: usize, options: bool) -> u64 {
    let plant = Fmu::instantiate(flexible_arm::INTERFACE.guid).unwrap();
    let controller = Fmu::instantiate(arm_controller::INTERFACE.guid).unwrap();
    assert_eq!(plant.set_real(flexible_arm::vr::J_H, j_h), OK);
    assert_eq!(controller.set_real(arm_controller::vr::J_H, j_h), OK);
    if options {
        // Gravity, damping and stiffening in both: the controller's nonlinear law and its
        // rotating-stiffness solve run on every torque read.
        use {arm_controller::vr as c, flexible_arm::vr as p};
        for (fmu, g, zeta, stiffening) in [
            (&plant, p::G, p::ZETA_1, p::GEOMETRIC_STIFFENING),
            (&controller, c::G, c::ZETA_1, c::GEOMETRIC_STIFFENING),
        ] {
            assert_eq!(fmu.set_real(g, 9.81), OK);
            assert_eq!(fmu.set_real(zeta, 0.02), OK);
            assert_eq!(fmi2::fmi2SetBoolean(fmu.c, &stiffening, 1, &1), OK);
        }
    }
    assert_eq!(controller.set_integer(arm_controller::vr::LAW, law), OK);
    plant.initialize();
    controller.initialize();
    let mut y = [0.0; 6];
    let mut torque = [0.0; 3];
    let mut other = [0.0; 6];
    let mut t = 0.0;
    let mut step = |t: &mut f64| {
        assert_eq!(
            fmi2GetReal(plant.c, PLANT_MEASURED.as_ptr(), 6, y.as_mut_ptr()),
            OK
        );
        assert_eq!(
            fmi2SetReal(controller.c, CONTROLLER_MEASURED.as_ptr(), 6, y.as_ptr()),
            OK
        );
        assert_eq!(
            fmi2GetReal(
                controller.c,
                CONTROLLER_OUT.as_ptr(),
                3,
                torque.as_mut_ptr()
            ),
            OK
        );
        let vr = flexible_arm::vr::TORQUE;
        assert_eq!(fmi2SetReal(plant.c, &vr, 1, &torque[0]), OK);
        assert_eq!(fmi2DoStep(plant.c, *t, h, 1), OK);
        assert_eq!(fmi2DoStep(controller.c, *t, h, 1), OK);
        for (vr, slot) in PLANT_OTHER.iter().zip(other.iter_mut()) {
            assert_eq!(fmi2GetReal(plant.c, vr, 1, slot), OK);
        }
        *t += h;
    };
    // A few steps first: initialization (and the first step's solver warm-up) may allocate.
    for _ in 0..10 {
        step(&mut t);
    }
    let n = allocations(|| {
        for _ in 0..steps {
            step(&mut t);
        }
    });
    assert!(y.iter().chain(&other).all(|v| v.is_finite()));
    n
}

#[test]
fn closed_loop_steps_allocate_nothing() {
    for (j_h, law, h, options) in [
        (2.0, 1, 1e-3, false),
        (2.0, 2, 1e-3, false),
        (0.0, 1, 2e-4, false),
        (0.0, 2, 2e-6, false),
        (2.0, 2, 1e-3, true),
    ] {
        assert_eq!(
            closed_loop_allocations(j_h, law, h, 5_000, options),
            0,
            "J_h = {j_h}, law = {law}, h = {h}, options {options}"
        );
    }
}

/// Reading outputs in initialization mode (state from the start values) allocates nothing either.
#[test]
fn reading_outputs_in_initialization_mode_allocates_nothing() {
    let plant = Fmu::instantiate(flexible_arm::INTERFACE.guid).unwrap();
    assert_eq!(plant.setup(None, 0.0, None), OK);
    assert_eq!(fmi2EnterInitializationMode(plant.c), OK);
    let mut y = [0.0; 6];
    let n = allocations(|| {
        assert_eq!(
            fmi2GetReal(plant.c, PLANT_MEASURED.as_ptr(), 6, y.as_mut_ptr()),
            OK
        );
    });
    assert_eq!(n, 0);
}

/// Model Exchange: an integrator's inner loop (fmi2SetTime, fmi2SetContinuousStates,
/// fmi2GetDerivatives, fmi2GetDirectionalDerivative for its Newton matrix, outputs,
/// fmi2CompletedIntegratorStep) allocates nothing after initialization.
#[test]
fn model_exchange_evaluations_allocate_nothing() {
    use flexible_arm::{vr, DERIVATIVES, STATES};
    use fmi2::{
        fmi2CompletedIntegratorStep, fmi2GetDerivatives, fmi2GetDirectionalDerivative,
        fmi2SetContinuousStates, fmi2SetTime,
    };
    for model in [1, 2] {
        let plant = Fmu::instantiate_me(flexible_arm::INTERFACE.guid).unwrap();
        assert_eq!(plant.set_integer(vr::MODEL, model), OK);
        plant.start_continuous_time();
        let mut x = [0.1, 0.01, 1e-4, 2.0, 0.1, 0.01];
        let mut dx = [0.0; 6];
        let mut column = [0.0; 6];
        let mut y = [0.0; 6];
        let h = 1e-4;
        let mut t = 0.0;
        let mut step = |t: &mut f64| {
            *t += h;
            assert_eq!(fmi2SetTime(plant.c, *t), OK);
            assert_eq!(plant.set_real(vr::TORQUE, (*t * 7.0).sin()), OK);
            assert_eq!(fmi2SetContinuousStates(plant.c, x.as_ptr(), 6), OK);
            assert_eq!(fmi2GetDerivatives(plant.c, dx.as_mut_ptr(), 6), OK);
            for state in STATES {
                let seed = [1.0];
                let known = [state];
                let s = fmi2GetDirectionalDerivative(
                    plant.c,
                    DERIVATIVES.as_ptr(),
                    6,
                    known.as_ptr(),
                    1,
                    seed.as_ptr(),
                    column.as_mut_ptr(),
                );
                assert_eq!(s, OK);
            }
            for (a, b) in x.iter_mut().zip(&dx) {
                *a += h * b;
            }
            assert_eq!(
                fmi2GetReal(plant.c, PLANT_OTHER.as_ptr(), 6, y.as_mut_ptr()),
                OK
            );
            let (mut enter, mut terminate) = (0, 0);
            assert_eq!(
                fmi2CompletedIntegratorStep(plant.c, 1, &mut enter, &mut terminate),
                OK
            );
        };
        for _ in 0..10 {
            step(&mut t);
        }
        let n = allocations(|| {
            for _ in 0..2_000 {
                step(&mut t);
            }
        });
        assert_eq!(n, 0, "model {model}");
        assert!(x.iter().chain(&column).all(|v| v.is_finite()));
    }
}

/// The laws, the quasi-steady deflection and the gradient with gravity, damping and stiffening,
/// on the normal path and where K_eff fails.
#[test]
fn laws_and_gradients_with_all_options_do_not_allocate() {
    let a = [1.42, 4.11, 7.2, 10.3, 13.4, 16.5, 19.6, 22.7];
    for n in [1, 2, 8] {
        // EI = 0.5 buckles upright under the payload's weight: the error path is exercised too.
        for ei in [60.0, 0.5] {
            let p = ArmParams {
                a: a[..n].to_vec(),
                ei,
                ..ArmParams::paper()
            };
            let options = PhysicsOptions {
                geometric_stiffening: true,
                zeta: vec![0.05; n],
                g: 9.81,
            };
            let d = CompositeDesign::with_options(
                &ArmMatrices::new(&p),
                &ControlParams::paper(),
                &options,
            )
            .unwrap();
            let mut x: Vec<f64> = (0..5 + 2 * n).map(|i| 0.01 * (i as f64).cos()).collect();
            x[3] = std::f64::consts::FRAC_PI_2;
            let (mut slow, mut fast) = (vec![0.0; x.len()], vec![0.0; x.len()]);
            let mut delta_bar = vec![0.0; n];
            let mut outcomes = (None, None);
            let count = allocations(|| {
                let (r, s) = split_inputs(&x, n);
                let t_bar = d.computed_torque(r, &s);
                let composite = d.composite(r, &s);
                let fast_t = d.fast_torque(t_bar, &s);
                let q = d.quasi_steady_deflection(t_bar, &s, &mut delta_bar);
                let g = d.torque_gradients(&x, &mut slow, &mut fast);
                outcomes = (
                    Some(composite.is_ok() && fast_t.is_ok()),
                    Some(q.is_ok() && g.is_ok()),
                );
                let _ = std::hint::black_box((t_bar, composite, fast_t));
            });
            assert_eq!(count, 0, "n = {n}, EI = {ei}");
            let fine = ei == 60.0;
            assert_eq!(outcomes, (Some(fine), Some(fine)), "n = {n}, EI = {ei}");
        }
    }
}

/// The FMI 3.0 closed loop of both FMUs with `n` modes (arrays read and written whole:
/// fmi3GetFloat64, fmi3SetFloat64, fmi3DoStep), and the plant's Model Exchange calls (time,
/// states, the input, derivatives, the forward and adjoint Jacobian, the completed step):
/// allocations after the first steps.
fn fmi3_allocations(n: u64) -> (u64, u64) {
    use flexarm_fmu::fmi3::interface::{ARM_CONTROLLER_FMI3, FLEXIBLE_ARM_FMI3};
    use fmi3::{x, Fmu3, Iface};
    let quiet = |fmu: &Fmu3| x::fmi3SetDebugLogging(fmu.c, 0, 0, std::ptr::null());
    let plant = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    let controller = Fmu3::new(&ARM_CONTROLLER_FMI3, Iface::CS);
    assert_eq!(quiet(&plant), OK);
    assert_eq!(quiet(&controller), OK);
    assert_eq!(plant.set_n_modes(n), OK);
    assert_eq!(controller.set_n_modes(n), OK);
    plant.initialize();
    controller.initialize();
    let out: Vec<u32> = MEASURED_FMI3.iter().map(|m| plant.vr(m)).collect();
    let inp: Vec<u32> = MEASURED_FMI3.iter().map(|m| controller.vr(m)).collect();
    let (tp, tc) = (plant.vr("torque"), controller.vr("torque"));
    let nv = 2 + 2 * n as usize;
    let mut y = vec![0.0; nv];
    let mut torque = 0.0;
    let h = 1e-3;
    let mut step = |i: usize| {
        let t = i as f64 * h;
        assert_eq!(
            x::fmi3GetFloat64(plant.c, out.as_ptr(), 4, y.as_mut_ptr(), nv),
            OK
        );
        assert_eq!(
            x::fmi3SetFloat64(controller.c, inp.as_ptr(), 4, y.as_ptr(), nv),
            OK
        );
        assert_eq!(x::fmi3GetFloat64(controller.c, &tc, 1, &mut torque, 1), OK);
        // The controller's torque is read, the plant driven gently: a loop of 8 modes at this
        // step would be unstable (the step guidance), and this test is about allocations.
        let gentle = 0.05 * torque.signum() * (5.0 * t).sin().abs();
        assert_eq!(x::fmi3SetFloat64(plant.c, &tp, 1, &gentle, 1), OK);
        assert_eq!(plant.step(t, h), OK);
        assert_eq!(controller.step(t, h), OK);
    };
    for i in 0..10 {
        step(i);
    }
    let cs = allocations(|| (10..400).for_each(&mut step));
    let me = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::ME);
    assert_eq!(quiet(&me), OK);
    assert_eq!(me.set_n_modes(n), OK);
    me.initialize();
    assert_eq!(x::fmi3EnterContinuousTimeMode(me.c), OK);
    let mut xs = vec![0.0; nv];
    let mut dx = vec![0.0; nv];
    let (mut enter, mut terminate) = (0u8, 0u8);
    // A solver's Jacobian: the state derivatives against the states and the torque, one column
    // per known element (forward) and one row per unknown element (adjoint).
    let unknowns: Vec<u32> = [
        "der(theta)",
        "der(delta)",
        "der(theta_dot)",
        "der(delta_dot)",
    ]
    .iter()
    .map(|m| me.vr(m))
    .collect();
    let knowns: Vec<u32> = MEASURED_FMI3.iter().map(|m| me.vr(m)).chain([tp]).collect();
    let mut seed = vec![0.0; nv + 1];
    let mut column = vec![0.0; nv];
    let mut row = vec![0.0; nv + 1];
    let mut evaluate = |i: usize| {
        xs[0] = 1e-3 * i as f64;
        assert_eq!(x::fmi3SetTime(me.c, 1e-3 * i as f64), OK);
        assert_eq!(x::fmi3SetContinuousStates(me.c, xs.as_ptr(), nv), OK);
        let torque = (7e-3 * i as f64).sin();
        assert_eq!(x::fmi3SetFloat64(me.c, &tp, 1, &torque, 1), OK);
        assert_eq!(
            x::fmi3GetContinuousStateDerivatives(me.c, dx.as_mut_ptr(), nv),
            OK
        );
        assert_eq!(x::fmi3GetContinuousStates(me.c, xs.as_mut_ptr(), nv), OK);
        for k in 0..nv + 1 {
            seed.iter_mut().for_each(|v| *v = 0.0);
            seed[k] = 1.0;
            let (u, kn) = (&unknowns, &knowns);
            assert_eq!(
                x::fmi3GetDirectionalDerivative(
                    me.c,
                    u.as_ptr(),
                    4,
                    kn.as_ptr(),
                    5,
                    seed.as_ptr(),
                    nv + 1,
                    column.as_mut_ptr(),
                    nv
                ),
                OK
            );
        }
        for k in 0..nv {
            column.iter_mut().for_each(|v| *v = 0.0);
            column[k] = 1.0;
            assert_eq!(
                x::fmi3GetAdjointDerivative(
                    me.c,
                    unknowns.as_ptr(),
                    4,
                    knowns.as_ptr(),
                    5,
                    column.as_ptr(),
                    nv,
                    row.as_mut_ptr(),
                    nv + 1
                ),
                OK
            );
        }
        assert_eq!(
            x::fmi3GetFloat64(me.c, out.as_ptr(), 4, y.as_mut_ptr(), nv),
            OK
        );
        assert_eq!(
            x::fmi3CompletedIntegratorStep(me.c, 1, &mut enter, &mut terminate),
            OK
        );
    };
    evaluate(0);
    let me_count = allocations(|| (1..200).for_each(&mut evaluate));
    (cs, me_count)
}

#[test]
fn fmi3_steps_and_model_exchange_calls_allocate_nothing() {
    for n in [1, 2, 5, 8] {
        assert_eq!(
            fmi3_allocations(n),
            (0, 0),
            "n_modes = {n}: (CS loop, ME calls)"
        );
    }
}
