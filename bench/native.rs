//! Native benchmarks of the two FMUs through the exported FMI functions, called in-process the way
//! an importer calls them (fmi2SetReal / fmi2DoStep / fmi2GetReal on instances made by
//! fmi2Instantiate), plus the same loop on the safe core without the FMI layer, the cost of one
//! right-hand side, and the floor estimate. Writes bench/out/native.json for bench/bench.py and
//! prints a table with its targets.
//!
//! `cargo bench --bench native` (add `-- --quick` for a short smoke run).

use flexarm_fmu::arm::{ArmDynamics, ArmMatrices, ArmParams, ModelVariant};
use flexarm_fmu::control::composite::{ArmMeasurement, CompositeDesign, ControlParams, Reference};
use flexarm_fmu::integrator::{Dopri5, OdeSystem, Tolerance};
use flexarm_fmu::interface::{arm_controller as ac, flexible_arm as fa};
use flexarm_fmu::test_kit::fmi2::{self, fmi2DoStep, fmi2GetReal, fmi2SetReal, Fmu, OK};
use flexarm_fmu::test_kit::fmi3;
use flexarm_fmu::test_kit::vrs::{CONTROLLER_MEASURED, PLANT_MEASURED};
use std::cell::RefCell;
use std::fmt::Write as _;
use std::hint::black_box;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

const THETA_REF: f64 = std::f64::consts::FRAC_PI_2;

/// The paper's four cases at the study's communication steps: (J_h, law, step).
const CASES: [(f64, i32, f64); 4] = [
    (2.0, 1, 1e-3),
    (2.0, 2, 1e-3),
    (0.0, 1, 2e-4),
    (0.0, 2, 2e-6),
];

/// The plant on the paper's equations (`model` = 1; the FMU's default is 2 = full): the ones the
/// core loop below and bench/scipy_arm.py integrate, so every side measures the same ODE.
fn paper_plant() -> Fmu {
    let plant = Fmu::instantiate(fa::INTERFACE.guid).unwrap();
    assert_eq!(plant.set_integer(fa::vr::MODEL, 1), OK);
    plant
}

fn law_name(law: i32) -> &'static str {
    if law == 1 {
        "computed_torque"
    } else {
        "composite"
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Median and 90th percentile of a sample (sorted in place), in the sample's unit.
fn stats(v: &mut [f64]) -> (f64, f64) {
    let m = median(v);
    (m, v[(v.len() * 9 / 10).min(v.len() - 1)])
}

/// Both FMUs, instantiated and initialized for one case.
struct Loop {
    plant: Fmu,
    controller: Fmu,
}

impl Loop {
    fn new(j_h: f64, law: i32, rtol: Option<f64>) -> Loop {
        let plant = paper_plant();
        let controller = Fmu::instantiate(ac::INTERFACE.guid).unwrap();
        assert_eq!(plant.set_real(fa::vr::J_H, j_h), OK);
        assert_eq!(controller.set_real(ac::vr::J_H, j_h), OK);
        assert_eq!(controller.set_integer(ac::vr::LAW, law), OK);
        // The controller designs on the plant's model: the paper's too, as the core loop does.
        assert_eq!(controller.set_integer(ac::vr::MODEL, 1), OK);
        for f in [&plant, &controller] {
            assert_eq!(f.setup(rtol, 0.0, None), OK);
            assert_eq!(fmi2::fmi2EnterInitializationMode(f.c), OK);
            assert_eq!(fmi2::fmi2ExitInitializationMode(f.c), OK);
        }
        Loop { plant, controller }
    }

    /// One communication step, every value exchanged: plant outputs -> controller inputs,
    /// controller torque -> plant input, then both fmi2DoStep. Returns the measured outputs
    /// at the step's start.
    #[inline(always)]
    fn step(&self, t: f64, h: f64, y: &mut [f64; 6]) {
        let mut torque = 0.0;
        let vr_t = ac::vr::TORQUE;
        let vr_p = fa::vr::TORQUE;
        let s = fmi2GetReal(self.plant.c, PLANT_MEASURED.as_ptr(), 6, y.as_mut_ptr())
            | fmi2SetReal(
                self.controller.c,
                CONTROLLER_MEASURED.as_ptr(),
                6,
                y.as_ptr(),
            )
            | fmi2GetReal(self.controller.c, &vr_t, 1, &mut torque)
            | fmi2SetReal(self.plant.c, &vr_p, 1, &torque)
            | fmi2DoStep(self.plant.c, t, h, 1)
            | fmi2DoStep(self.controller.c, t, h, 1);
        assert_eq!(s, OK, "{:?}", self.plant.messages());
    }

    fn outputs(&self) -> [f64; 6] {
        let mut y = [0.0; 6];
        assert_eq!(
            fmi2GetReal(self.plant.c, PLANT_MEASURED.as_ptr(), 6, y.as_mut_ptr()),
            OK
        );
        y
    }
}

struct LoopRun {
    wall: f64,
    steps: usize,
    y_end: [f64; 6],
}

/// The closed loop through the FMI functions from 0 to t_end, untimed inside.
fn run_loop(j_h: f64, law: i32, h: f64, t_end: f64, rtol: Option<f64>) -> LoopRun {
    let lp = Loop::new(j_h, law, rtol);
    let steps = (t_end / h).round() as usize;
    let mut y = [0.0; 6];
    let start = Instant::now();
    for i in 0..steps {
        lp.step(i as f64 * h, h, &mut y);
    }
    let wall = start.elapsed().as_secs_f64();
    LoopRun {
        wall,
        steps,
        y_end: lp.outputs(),
    }
}

/// Per-step times of the closed loop (each communication step timed on its own), in seconds.
fn timed_loop(j_h: f64, law: i32, h: f64, steps: usize) -> Vec<f64> {
    let lp = Loop::new(j_h, law, None);
    let mut y = [0.0; 6];
    let mut out = Vec::with_capacity(steps);
    for i in 0..steps {
        let t0 = Instant::now();
        lp.step(i as f64 * h, h, &mut y);
        out.push(t0.elapsed().as_secs_f64());
    }
    out
}

/// The plant alone: the torque comes from the composite law evaluated in the bench (closed-loop
/// like), and each step's fmi2SetReal(torque), fmi2DoStep and fmi2GetReal(6 outputs) are timed
/// apart. Returns (set, step, get, all three) samples in seconds.
fn timed_plant(h: f64, steps: usize) -> [Vec<f64>; 4] {
    let p = ArmParams::paper();
    let design = CompositeDesign::new(&ArmMatrices::new(&p), &ControlParams::paper()).unwrap();
    let plant = paper_plant();
    plant.initialize();
    let mut y = [0.0; 6];
    let mut samples: [Vec<f64>; 4] = std::array::from_fn(|_| Vec::with_capacity(steps));
    let vr = fa::vr::TORQUE;
    assert_eq!(
        fmi2GetReal(plant.c, PLANT_MEASURED.as_ptr(), 6, y.as_mut_ptr()),
        OK
    );
    for i in 0..steps {
        let torque = law_torque(&design, 2, &y);
        let t0 = Instant::now();
        let a = fmi2SetReal(plant.c, &vr, 1, &torque);
        let t1 = Instant::now();
        let b = fmi2DoStep(plant.c, i as f64 * h, h, 1);
        let t2 = Instant::now();
        let c = fmi2GetReal(plant.c, PLANT_MEASURED.as_ptr(), 6, y.as_mut_ptr());
        let t3 = Instant::now();
        assert_eq!(a | b | c, OK);
        samples[0].push((t1 - t0).as_secs_f64());
        samples[1].push((t2 - t1).as_secs_f64());
        samples[2].push((t3 - t2).as_secs_f64());
        samples[3].push((t3 - t0).as_secs_f64());
    }
    samples
}

/// The controller's law on (theta, theta_dot, delta1, delta2, delta_dot1, delta_dot2).
fn law_torque(design: &CompositeDesign, law: i32, y: &[f64; 6]) -> f64 {
    let reference = Reference {
        theta: THETA_REF,
        theta_dot: 0.0,
        theta_ddot: 0.0,
    };
    let m = ArmMeasurement {
        theta: y[0],
        theta_dot: y[1],
        delta: &y[2..4],
        delta_dot: &y[4..6],
    };
    let slow = design.computed_torque(reference, &m);
    if law == 1 {
        slow
    } else {
        slow + design.fast_torque(slow, &m).unwrap()
    }
}

struct CoreRun {
    wall: f64,
    evaluations: u64,
    accepted: u64,
    rejected: u64,
    cheap_accepted: u64,
    cheap_rejected: u64,
    y_end: [f64; 6],
}

/// The same sampled loop on the safe core (ArmDynamics + Dopri5 + CompositeDesign), no FMI layer.
fn core_loop(j_h: f64, law: i32, h: f64, t_end: f64, rtol: f64) -> CoreRun {
    core_loop_with(j_h, law, h, t_end, rtol, true)
}

/// `core_loop` with the integrator's cheap pair allowed or not.
fn core_loop_with(j_h: f64, law: i32, h: f64, t_end: f64, rtol: f64, cheap_pair: bool) -> CoreRun {
    let p = ArmParams {
        j_h,
        ..ArmParams::paper()
    };
    let design = CompositeDesign::new(&ArmMatrices::new(&p), &ControlParams::paper()).unwrap();
    let mut dynamics = ArmDynamics::new(&p, ModelVariant::Paper).unwrap();
    let mut solver = Dopri5::new(6);
    solver.cheap_pair = cheap_pair;
    let mut y = vec![0.0; 6];
    let tol = Tolerance::from_rtol(rtol);
    let steps = (t_end / h).round() as usize;
    let start = Instant::now();
    for i in 0..steps {
        let m = [y[0], y[3], y[1], y[2], y[4], y[5]];
        dynamics.torque = law_torque(&design, law, &m);
        let t = i as f64 * h;
        solver.advance(&dynamics, &mut y, t, t + h, tol).unwrap();
    }
    let wall = start.elapsed().as_secs_f64();
    CoreRun {
        wall,
        evaluations: solver.evaluations,
        accepted: solver.accepted,
        rejected: solver.rejected,
        cheap_accepted: solver.cheap_accepted,
        cheap_rejected: solver.cheap_rejected,
        y_end: [y[0], y[3], y[1], y[2], y[4], y[5]],
    }
}

/// The closed loop's six FMI calls of each communication step, each timed apart; in the order
/// of `Loop::step`.
fn timed_calls(j_h: f64, law: i32, h: f64, steps: usize) -> [Vec<f64>; 6] {
    let lp = Loop::new(j_h, law, None);
    let mut samples: [Vec<f64>; 6] = std::array::from_fn(|_| Vec::with_capacity(steps));
    let mut y = [0.0; 6];
    let mut torque = 0.0;
    let (vr_t, vr_p) = (ac::vr::TORQUE, fa::vr::TORQUE);
    for i in 0..steps {
        let t = i as f64 * h;
        let mut s = OK;
        let t0 = Instant::now();
        s |= fmi2GetReal(lp.plant.c, PLANT_MEASURED.as_ptr(), 6, y.as_mut_ptr());
        let t1 = Instant::now();
        s |= fmi2SetReal(lp.controller.c, CONTROLLER_MEASURED.as_ptr(), 6, y.as_ptr());
        let t2 = Instant::now();
        s |= fmi2GetReal(lp.controller.c, &vr_t, 1, &mut torque);
        let t3 = Instant::now();
        s |= fmi2SetReal(lp.plant.c, &vr_p, 1, &torque);
        let t4 = Instant::now();
        s |= fmi2DoStep(lp.plant.c, t, h, 1);
        let t5 = Instant::now();
        s |= fmi2DoStep(lp.controller.c, t, h, 1);
        let t6 = Instant::now();
        assert_eq!(s, OK);
        for (k, (a, b)) in [(t0, t1), (t1, t2), (t2, t3), (t3, t4), (t4, t5), (t5, t6)]
            .into_iter()
            .enumerate()
        {
            samples[k].push((b - a).as_secs_f64());
        }
    }
    samples
}

/// The continuous closed loop (law evaluated inside the right-hand side): the evaluations an
/// adaptive Dopri5 needs for the accuracy alone, without communication points.
struct Continuous {
    dynamics: RefCell<ArmDynamics>,
    design: CompositeDesign,
    law: i32,
}

impl OdeSystem for Continuous {
    fn dim(&self) -> usize {
        6
    }
    fn rhs(&self, y: &[f64], dy: &mut [f64]) {
        let m = [y[0], y[3], y[1], y[2], y[4], y[5]];
        let mut d = self.dynamics.borrow_mut();
        d.torque = law_torque(&self.design, self.law, &m);
        d.rhs(y, dy);
    }
}

fn continuous_evaluations(j_h: f64, law: i32, t_end: f64, rtol: f64) -> (u64, f64) {
    let p = ArmParams {
        j_h,
        ..ArmParams::paper()
    };
    let sys = Continuous {
        dynamics: RefCell::new(ArmDynamics::new(&p, ModelVariant::Paper).unwrap()),
        design: CompositeDesign::new(&ArmMatrices::new(&p), &ControlParams::paper()).unwrap(),
        law,
    };
    let mut solver = Dopri5::new(6);
    let mut y = vec![0.0; 6];
    let start = Instant::now();
    solver
        .advance(&sys, &mut y, 0.0, t_end, Tolerance::from_rtol(rtol))
        .unwrap();
    (solver.evaluations, start.elapsed().as_secs_f64())
}

/// Seconds per right-hand side evaluation, in a tight loop.
fn rhs_cost() -> f64 {
    let mut d = ArmDynamics::new(&ArmParams::paper(), ModelVariant::Paper).unwrap();
    d.torque = 3.0;
    let mut y = [0.1, 1e-3, -2e-4, 0.5, 1e-2, -3e-3];
    let mut dy = [0.0; 6];
    let n = 20_000_000;
    let start = Instant::now();
    for _ in 0..n {
        d.rhs(black_box(&y), &mut dy);
        y[5] += black_box(dy[5]) * 1e-30;
    }
    black_box(dy);
    start.elapsed().as_secs_f64() / n as f64
}

fn timer_overhead() -> f64 {
    let mut v: Vec<f64> = (0..200_000)
        .map(|_| {
            let t0 = Instant::now();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    median(&mut v)
}

/// Floating-point operations counted in the source (paper variant, 2 modes, state of 6):
/// one right-hand side: 17 for r, 15 for M0^-1 r; one Dopri5 trial step: 6 evaluations plus
/// 288 for the stage sums and 114 for the error norm; one step of the cheap 3(2) pair: 2
/// evaluations plus 78 for the stage sums and 72 for the error norm; one communication step adds
/// the restart evaluation f(y0) (the torque changed) and the controller law (~25).
const FLOPS_RHS: f64 = 32.0;
const FLOPS_STEP_EXTRA: f64 = 402.0;
const FLOPS_CHEAP_EXTRA: f64 = 150.0;
const FLOPS_LAW: f64 = 25.0;
/// Nominal scalar rate for the floor: 2 flops per cycle at the 2.1 GHz this machine reports.
const FLOP_RATE: f64 = 2.0 * 2.1e9;

struct Json(String);
impl Json {
    fn kv(&mut self, k: &str, v: impl std::fmt::Display) {
        let _ = write!(self.0, "\"{k}\": {v}, ");
    }
}

fn f(v: f64) -> String {
    if v.is_finite() {
        format!("{v:e}")
    } else {
        "null".into()
    }
}

/// FMI 3.0 against FMI 2.0 on the same plant (the default FMUs: full model, 2 modes), the same
/// torques (the composite law on the FMI 2.0 plant's outputs): fmi2DoStep and fmi3DoStep timed
/// alternately, step by step, the first of the two swapped every step. Returns the samples of
/// (fmi2DoStep, fmi3DoStep) in seconds.
fn fmi2_vs_fmi3(h: f64, steps: usize) -> (Vec<f64>, Vec<f64>) {
    use flexarm_fmu::fmi3::interface::FLEXIBLE_ARM_FMI3;
    let p = ArmParams::paper();
    let design = CompositeDesign::new(&ArmMatrices::new(&p), &ControlParams::paper()).unwrap();
    let two = Fmu::instantiate(fa::INTERFACE.guid).unwrap();
    two.initialize();
    let three = fmi3::Fmu3::new(&FLEXIBLE_ARM_FMI3, fmi3::Iface::CS);
    // SAFETY: a live instance; logging off as an importer's default.
    assert_eq!(
        fmi3::x::fmi3SetDebugLogging(three.c, 0, 0, std::ptr::null()),
        OK
    );
    three.initialize();
    let vr2 = fa::vr::TORQUE;
    let mut y = [0.0; 6];
    let (mut a, mut b) = (Vec::with_capacity(steps), Vec::with_capacity(steps));
    let (mut e, mut term, mut early, mut last) = (0u8, 0u8, 0u8, 0.0);
    for i in 0..steps {
        assert_eq!(
            fmi2GetReal(two.c, PLANT_MEASURED.as_ptr(), 6, y.as_mut_ptr()),
            OK
        );
        let torque = law_torque(&design, 2, &y);
        assert_eq!(fmi2SetReal(two.c, &vr2, 1, &torque), OK);
        assert_eq!(three.set("torque", &[torque]), OK);
        let t = i as f64 * h;
        let time2 = || {
            let t0 = Instant::now();
            let s = fmi2DoStep(two.c, t, h, 1);
            let d = t0.elapsed().as_secs_f64();
            assert_eq!(s, OK);
            d
        };
        let mut time3 = || {
            let t0 = Instant::now();
            // SAFETY: a live instance and valid output pointers.
            let s = fmi3::x::fmi3DoStep(three.c, t, h, 1, &mut e, &mut term, &mut early, &mut last);
            let d = t0.elapsed().as_secs_f64();
            assert_eq!(s, OK);
            d
        };
        if i % 2 == 0 {
            a.push(time2());
            b.push(time3());
        } else {
            b.push(time3());
            a.push(time2());
        }
    }
    // The same model and stepper: the same state at the end.
    assert_eq!(three.get("theta")[0], two.get_real(fa::vr::THETA));
    (a, b)
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    if std::env::args().any(|a| a == "--fmi3") {
        // The FMI 3.0 against FMI 2.0 step alone (section 6 below).
        let mut report = String::new();
        fmi3_section(quick, &mut report, &mut Vec::new());
        print!("{report}");
        return;
    }
    if std::env::args().any(|a| a == "--profile") {
        // For valgrind --tool=callgrind (20000 steps) or perf (`--profile 5` for 5 s): the J_h = 0
        // composite loop alone.
        let t_end = std::env::args()
            .skip_while(|a| a != "--profile")
            .nth(1)
            .and_then(|a| a.parse().ok())
            .unwrap_or(0.04);
        let r = run_loop(0.0, 2, 2e-6, t_end, None);
        println!("{} steps in {:.4} s", r.steps, r.wall);
        return;
    }
    let horizon = if quick { 0.5 } else { 5.0 };
    let mut json = Json(String::from("{"));
    let mut report = String::new();
    let mut targets: Vec<(String, bool, String)> = Vec::new();
    json.kv("quick", quick);
    json.kv("horizon", horizon);
    json.kv("load_before", load_average());
    json.kv(
        "cores",
        std::thread::available_parallelism().map_or(1, |n| n.get()),
    );

    let mut busy = vec![("start", busy_cores())];
    let overhead = timer_overhead();
    json.kv("timer_overhead_s", f(overhead));
    let _ = writeln!(
        report,
        "timer overhead (Instant::now + elapsed): {:.1} ns",
        overhead * 1e9
    );

    // 1. The plant alone.
    let _ = writeln!(report, "\nplant alone (J_h = 2, composite-law torque computed in the bench, default tolerance), per communication step, median [p90]:");
    let mut plant_json = String::from("[");
    for (h, steps) in [(1e-3, 5000usize), (1e-4, 50_000), (2e-6, 250_000)] {
        let steps = if quick { steps / 5 } else { steps };
        let mut med = [0.0; 4];
        let mut p90 = [0.0; 4];
        // Three runs pooled.
        let mut pooled: [Vec<f64>; 4] = Default::default();
        for _ in 0..3 {
            let s = timed_plant(h, steps);
            for (p, s) in pooled.iter_mut().zip(s) {
                p.extend(s);
            }
        }
        for i in 0..4 {
            (med[i], p90[i]) = stats(&mut pooled[i]);
        }
        let _ = writeln!(
            report,
            "  h = {h:7.0e}: SetReal {:6.1} ns, DoStep {:7.1} ns [{:7.1}], GetReal(6) {:6.1} ns, all three {:7.1} ns [{:7.1}] (each includes one timer overhead)",
            med[0] * 1e9, med[1] * 1e9, p90[1] * 1e9, med[2] * 1e9, med[3] * 1e9, p90[3] * 1e9
        );
        let _ = write!(
            plant_json,
            "{{\"h\": {}, \"samples\": {}, \"set_median\": {}, \"dostep_median\": {}, \"dostep_p90\": {}, \"get_median\": {}, \"all_median\": {}, \"all_p90\": {}}},",
            f(h), 3 * steps, f(med[0]), f(med[1]), f(p90[1]), f(med[2]), f(med[3]), f(p90[3])
        );
        if h == 1e-3 {
            let v = med[1] - overhead;
            targets.push((
                "plant fmi2DoStep at 1 ms, default tolerance, median <= 0.5 us".into(),
                v <= 0.5e-6,
                format!(
                    "{:.3} us (timer overhead removed; {:.3} us raw)",
                    v * 1e6,
                    med[1] * 1e6
                ),
            ));
        }
    }
    plant_json.pop();
    plant_json.push(']');
    json.kv("plant", plant_json);

    // 2. Closed loop, the paper's four cases.
    busy.push(("closed_loop", busy_cores()));
    let _ = writeln!(
        report,
        "\nclosed loop, both FMUs, every value exchanged each step, 0..{horizon} s:"
    );
    let mut cases_json = String::from("[");
    let mut worst_step_median: f64 = 0.0;
    for &(j_h, law, h) in &CASES {
        let fmi = run_loop(j_h, law, h, horizon, None);
        let core = core_loop(j_h, law, h, horizon, Tolerance::DEFAULT_RTOL);
        assert_eq!(
            fmi.y_end, core.y_end,
            "the FMUs and the core must agree bit for bit"
        );
        let timed_steps = fmi.steps.min(200_000);
        let mut per = timed_loop(j_h, law, h, timed_steps);
        let (step_med, step_p90) = stats(&mut per);
        worst_step_median = worst_step_median.max(step_med - overhead);
        let (cont_evals, cont_wall) =
            continuous_evaluations(j_h, law, horizon, Tolerance::DEFAULT_RTOL);
        let flops = core.evaluations as f64 * FLOPS_RHS
            + (core.accepted + core.rejected) as f64 * FLOPS_STEP_EXTRA
            + (core.cheap_accepted + core.cheap_rejected) as f64 * FLOPS_CHEAP_EXTRA
            + fmi.steps as f64 * FLOPS_LAW;
        let floor = flops / FLOP_RATE;
        let cont_floor = (cont_evals as f64 * (FLOPS_RHS + FLOPS_LAW)
            + cont_evals as f64 / 6.0 * FLOPS_STEP_EXTRA)
            / FLOP_RATE;
        let _ = writeln!(
            report,
            "  J_h = {j_h}, {:15} h = {h:.0e}: {:8} steps, wall {:9.4} s ({:6.3} us/step, {:.3e} steps/s), step median {:.3} us [p90 {:.3}]; core without FMI {:9.4} s; {} RHS evals ({} accepted, {} rejected Dormand-Prince steps, {} accepted, {} rejected cheap-pair steps); floor {:.4} s (FMU/floor {:.1}x); continuous loop needs {} evals ({:.4} s, floor {:.5} s); theta(T) = {:.10}, delta_1(T) = {:.6e}",
            law_name(law), fmi.steps, fmi.wall, fmi.wall / fmi.steps as f64 * 1e6, fmi.steps as f64 / fmi.wall,
            step_med * 1e6, step_p90 * 1e6, core.wall, core.evaluations, core.accepted, core.rejected, core.cheap_accepted, core.cheap_rejected, floor, fmi.wall / floor,
            cont_evals, cont_wall, cont_floor, fmi.y_end[0], fmi.y_end[2]
        );
        let _ = write!(
            cases_json,
            "{{\"J_h\": {j_h}, \"law\": \"{}\", \"h\": {}, \"steps\": {}, \"wall\": {}, \"steps_per_s\": {}, \"step_median\": {}, \"step_p90\": {}, \"core_wall\": {}, \"evaluations\": {}, \"accepted\": {}, \"rejected\": {}, \"cheap_accepted\": {}, \"cheap_rejected\": {}, \"flops\": {}, \"floor\": {}, \"continuous_evaluations\": {}, \"continuous_wall\": {}, \"continuous_floor\": {}, \"theta_end\": {}, \"delta1_end\": {}}},",
            law_name(law), f(h), fmi.steps, f(fmi.wall), f(fmi.steps as f64 / fmi.wall), f(step_med), f(step_p90),
            f(core.wall), core.evaluations, core.accepted, core.rejected, core.cheap_accepted, core.cheap_rejected, f(flops), f(floor), cont_evals,
            f(cont_wall), f(cont_floor), f(fmi.y_end[0]), f(fmi.y_end[2])
        );
        if j_h == 0.0 && law == 2 {
            let full = fmi.wall * 5.0 / horizon;
            targets.push((
                "J_h = 0 composite, 5 s at 2 us natively <= 0.4 s".into(),
                full <= 0.4,
                format!("{full:.3} s{}", if quick { " (extrapolated)" } else { "" }),
            ));
            let floor_step = floor / fmi.steps as f64;
            let per_step = fmi.wall / fmi.steps as f64;
            targets.push((
                "J_h = 0 composite closed-loop step <= 1.5 x its counted-flops floor".into(),
                per_step <= 1.5 * floor_step,
                format!(
                    "{:.3} us against {:.3} us ({:.2}x; see the account above)",
                    per_step * 1e6,
                    floor_step * 1e6,
                    per_step / floor_step
                ),
            ));
        }
    }
    cases_json.pop();
    cases_json.push(']');
    json.kv("cases", cases_json);

    // 2b. Tiny steps: the J_h = 0 composite case at 2 us on the core loop, the integrator's cheap
    // pair allowed (as in the FMU) and not, each against Dormand-Prince alone at rtol = 1e-12.
    let tiny_h = 2e-6;
    let reference = core_loop_with(0.0, 2, tiny_h, horizon, 1e-12, false);
    let _ = writeln!(
        report,
        "\ntiny steps, J_h = 0 composite at 2 us, core loop, 0..{horizon} s, error at the end against Dormand-Prince alone at rtol = 1e-12:"
    );
    let mut tiny_json = String::from("[");
    for (name, cheap) in [
        ("cheap pair allowed", true),
        ("Dormand-Prince alone", false),
    ] {
        let mut walls = Vec::new();
        let mut run = core_loop_with(0.0, 2, tiny_h, horizon, Tolerance::DEFAULT_RTOL, cheap);
        walls.push(run.wall);
        for _ in 0..2 {
            run = core_loop_with(0.0, 2, tiny_h, horizon, Tolerance::DEFAULT_RTOL, cheap);
            walls.push(run.wall);
        }
        let wall = median(&mut walls);
        let e_theta = (run.y_end[0] - reference.y_end[0]).abs();
        let e_delta = (run.y_end[2] - reference.y_end[2]).abs();
        let _ = writeln!(
            report,
            "  {name:21}: {wall:.4} s (median of 3), {} evaluations ({} Dormand-Prince, {} cheap steps), |err theta| {e_theta:.2e}, |err delta_1| {e_delta:.2e}",
            run.evaluations,
            run.accepted + run.rejected,
            run.cheap_accepted + run.cheap_rejected
        );
        let _ = write!(
            tiny_json,
            "{{\"pair\": \"{name}\", \"horizon\": {}, \"wall\": {}, \"evaluations\": {}, \"err_theta\": {}, \"err_delta1\": {}}},",
            f(horizon),
            f(wall),
            run.evaluations,
            f(e_theta),
            f(e_delta)
        );
    }
    tiny_json.pop();
    tiny_json.push(']');
    json.kv("tiny_steps", tiny_json);

    // 2c. Where the closed-loop step goes: the J_h = 0 composite case's six FMI calls timed one
    // by one (timer overhead removed), beside the core loop without the FMI layer.
    let calls = timed_calls(0.0, 2, tiny_h, if quick { 50_000 } else { 200_000 });
    let names = [
        "plant fmi2GetReal(6)",
        "controller fmi2SetReal(6)",
        "controller fmi2GetReal(torque)",
        "plant fmi2SetReal(torque)",
        "plant fmi2DoStep",
        "controller fmi2DoStep",
    ];
    let core = core_loop(0.0, 2, tiny_h, horizon, Tolerance::DEFAULT_RTOL);
    let core_step = core.wall / (horizon / tiny_h).round();
    let _ = writeln!(
        report,
        "\nclosed-loop step account, J_h = 0 composite at 2 us (medians per call, timer overhead removed):"
    );
    let mut account_json = String::from("[");
    let mut total = 0.0;
    for (name, mut samples) in names.iter().zip(calls) {
        let m = (median(&mut samples) - overhead).max(0.0);
        total += m;
        let _ = writeln!(report, "  {name:31} {:7.1} ns", m * 1e9);
        let _ = write!(
            account_json,
            "{{\"call\": \"{name}\", \"median\": {}}},",
            f(m)
        );
    }
    let _ = writeln!(
        report,
        "  sum of the calls {:.1} ns; the same step on the core without the FMI layer (law, Dormand-Prince or the cheap pair, the arm's equations) {:.1} ns",
        total * 1e9,
        core_step * 1e9
    );
    account_json.pop();
    account_json.push(']');
    json.kv("step_account", account_json);
    json.kv("step_account_core", f(core_step));
    targets.push((
        "closed-loop communication step median <= 1 us (worst of the 4 cases)".into(),
        worst_step_median <= 1e-6,
        format!("{:.3} us (timer overhead removed)", worst_step_median * 1e6),
    ));
    let rhs = rhs_cost();
    json.kv("rhs_cost_s", f(rhs));
    json.kv("flops_rhs", FLOPS_RHS);
    json.kv("flop_rate", f(FLOP_RATE));
    let _ = writeln!(
        report,
        "\none right-hand side: {:.2} ns ({FLOPS_RHS} flops: {:.2} flops/ns)",
        rhs * 1e9,
        FLOPS_RHS / (rhs * 1e9)
    );

    // 3. Work-precision of the FMU integrator: J_h = 2 composite at 1 ms, tolerance through
    // fmi2SetupExperiment, error at the horizon against rtol = 1e-12.
    let wp_case = (2.0, 2, 1e-3);
    let reference = run_loop(wp_case.0, wp_case.1, wp_case.2, 5.0, Some(1e-12));
    let mut wp_json = String::from("[");
    let _ = writeln!(
        report,
        "\nwork-precision, J_h = 2 composite at 1 ms, 5 s, error at 5 s vs rtol = 1e-12:"
    );
    for rtol in [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10] {
        let mut walls: Vec<f64> = Vec::new();
        let mut y = [0.0; 6];
        for _ in 0..if quick { 1 } else { 5 } {
            let r = run_loop(wp_case.0, wp_case.1, wp_case.2, 5.0, Some(rtol));
            walls.push(r.wall);
            y = r.y_end;
        }
        let wall = median(&mut walls);
        let e_theta = (y[0] - reference.y_end[0]).abs();
        let e_delta = (y[2] - reference.y_end[2]).abs();
        let core = core_loop(wp_case.0, wp_case.1, wp_case.2, 5.0, rtol);
        let _ = writeln!(
            report,
            "  rtol {rtol:.0e}: wall {:.5} s, |err theta| {e_theta:.2e}, |err delta_1| {e_delta:.2e}, {} evals",
            wall, core.evaluations
        );
        let _ = write!(
            wp_json,
            "{{\"rtol\": {}, \"wall\": {}, \"err_theta\": {}, \"err_delta1\": {}, \"evaluations\": {}}},",
            f(rtol), f(wall), f(e_theta), f(e_delta), core.evaluations
        );
    }
    wp_json.pop();
    wp_json.push(']');
    json.kv("work_precision", wp_json);
    json.kv(
        "work_precision_reference",
        format!(
            "{{\"theta\": {}, \"delta1\": {}}}",
            f(reference.y_end[0]),
            f(reference.y_end[2])
        ),
    );

    // 3b. Work-precision on the plant alone, the same ODE SciPy solves in bench/bench.py: J_h = 2,
    // torque held at 1 N m from rest for 5 s, communication step 0.1 s (the integrator's error
    // control, not the communication grid, sets the steps).
    let mut wpo_json = String::from("[");
    let _ = writeln!(
        report,
        "\nwork-precision, plant alone, T = 1 N m held, 5 s in 0.1 s steps:"
    );
    for rtol in [
        1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12,
    ] {
        let mut walls = Vec::new();
        let mut y = [0.0; 6];
        for _ in 0..if quick { 1 } else { 7 } {
            let (w, yy) = open_loop(rtol);
            walls.push(w);
            y = yy;
        }
        let wall = median(&mut walls);
        let _ = writeln!(
            report,
            "  rtol {rtol:.0e}: wall {:.2} us, theta(5) = {:.15e}, delta_1(5) = {:.15e}",
            wall * 1e6,
            y[0],
            y[2]
        );
        let _ = write!(
            wpo_json,
            "{{\"rtol\": {}, \"wall\": {}, \"theta\": {:.17e}, \"delta1\": {:.17e}}},",
            f(rtol),
            f(wall),
            y[0],
            y[2]
        );
    }
    wpo_json.pop();
    wpo_json.push(']');
    json.kv("work_precision_open_loop", wpo_json);

    // 4. Scaling against simulated time and communication step (J_h = 2 composite).
    let _ = writeln!(report, "\nscaling, J_h = 2 composite, default tolerance:");
    let mut sc_json = String::from("[");
    for t_end in [0.5, 1.0, 2.0, 5.0, 10.0, 20.0] {
        let r = run_loop(2.0, 2, 1e-3, t_end, None);
        let _ = writeln!(
            report,
            "  T = {t_end:5} s at 1 ms: {:.5} s ({:.3} us/step)",
            r.wall,
            r.wall / r.steps as f64 * 1e6
        );
        let _ = write!(
            sc_json,
            "{{\"kind\": \"time\", \"t_end\": {}, \"h\": 1e-3, \"wall\": {}, \"steps\": {}}},",
            f(t_end),
            f(r.wall),
            r.steps
        );
    }
    for h in [5e-3, 2e-3, 1e-3, 5e-4, 2e-4, 1e-4, 5e-5, 2e-5, 1e-5, 2e-6] {
        let t_end = if h < 1e-4 { 0.5 } else { 5.0 };
        let r = run_loop(2.0, 2, h, t_end, None);
        let _ = writeln!(
            report,
            "  h = {h:.0e} over {t_end} s: {:.5} s ({:.3} us/step, {:.4} s per simulated s)",
            r.wall,
            r.wall / r.steps as f64 * 1e6,
            r.wall / t_end
        );
        let _ = write!(
            sc_json,
            "{{\"kind\": \"step\", \"t_end\": {}, \"h\": {}, \"wall\": {}, \"steps\": {}}},",
            f(t_end),
            f(h),
            f(r.wall),
            r.steps
        );
    }
    sc_json.pop();
    sc_json.push(']');
    json.kv("scaling", sc_json);

    // 5. Parameter sweep: J_h from 0.05 to 2 in 40 values, both laws, 1 and 2 threads.
    let sweep_t = if quick { 0.2 } else { 1.0 };
    let jobs: Vec<(f64, i32, f64)> = (0..40)
        .flat_map(|i| {
            let j_h = 0.05 + (2.0 - 0.05) * i as f64 / 39.0;
            [1, 2].map(|law| (j_h, law, sweep_step(j_h, law)))
        })
        .collect();
    let total_steps: usize = jobs.iter().map(|j| (sweep_t / j.2).round() as usize).sum();
    let mut sweep_json = String::from("[");
    let mut results_by_threads = Vec::new();
    let _ = writeln!(report, "\nsweep: 80 runs (40 J_h in [0.05, 2] x 2 laws) over {sweep_t} s, {total_steps} communication steps in all:");
    for threads in [1usize, 2] {
        let next = AtomicUsize::new(0);
        let start = Instant::now();
        let mut out: Vec<(usize, [f64; 6])> = std::thread::scope(|s| {
            let handles: Vec<_> = (0..threads)
                .map(|_| {
                    s.spawn(|| {
                        let mut mine = Vec::new();
                        loop {
                            let k = next.fetch_add(1, Ordering::Relaxed);
                            let Some(&(j_h, law, h)) = jobs.get(k) else {
                                break;
                            };
                            mine.push((k, run_loop(j_h, law, h, sweep_t, None).y_end));
                        }
                        mine
                    })
                })
                .collect();
            handles
                .into_iter()
                .flat_map(|h| h.join().unwrap())
                .collect()
        });
        let wall = start.elapsed().as_secs_f64();
        out.sort_by_key(|r| r.0);
        let _ = writeln!(
            report,
            "  {threads} thread(s): {wall:.3} s, {:.1} runs/s, {:.3e} steps/s",
            80.0 / wall,
            total_steps as f64 / wall
        );
        let _ = write!(
            sweep_json,
            "{{\"threads\": {threads}, \"wall\": {}, \"runs\": 80, \"steps\": {total_steps}, \"t_end\": {}}},",
            f(wall),
            f(sweep_t)
        );
        results_by_threads.push(out);
    }
    assert_eq!(
        results_by_threads[0], results_by_threads[1],
        "the sweep must give the same bits on 1 and 2 threads"
    );
    let steps_json: Vec<String> = jobs
        .iter()
        .map(|(j, l, h)| format!("[{}, {l}, {}]", f(*j), f(*h)))
        .collect();
    sweep_json.pop();
    sweep_json.push(']');
    json.kv("sweep", sweep_json);
    json.kv("sweep_jobs", format!("[{}]", steps_json.join(", ")));

    // 6. FMI 3.0 against FMI 2.0, side by side.
    busy.push(("fmi3", busy_cores()));
    let fmi3_json = fmi3_section(quick, &mut report, &mut targets);
    json.kv("fmi3_vs_fmi2", fmi3_json);
    let busy_json: Vec<String> = busy
        .iter()
        .map(|(part, b)| format!("\"{part}\": {}", f(*b)))
        .collect();
    json.kv("busy", format!("{{{}}}", busy_json.join(", ")));

    let _ = writeln!(
        report,
        "\ntargets (wall clock; cores busy with other work before the parts: {}):",
        busy.iter()
            .map(|(part, b)| format!("{part} {b:.2}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mut tj = String::from("[");
    for (name, met, value) in &targets {
        let _ = writeln!(
            report,
            "  [{}] {name}: {value}",
            if *met { "met" } else { "NOT met" }
        );
        let _ = write!(
            tj,
            "{{\"target\": \"{name}\", \"met\": {met}, \"value\": \"{value}\"}},"
        );
    }
    tj.pop();
    tj.push(']');
    json.kv("targets", tj);
    json.0.truncate(json.0.len() - 2);
    json.0.push('}');
    print!("{report}");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/out");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("native.json"), &json.0).unwrap();
    std::fs::write(dir.join("native.txt"), &report).unwrap();
    println!("wrote {}", dir.join("native.json").display());
}

/// The 1-minute load average (Linux), NaN elsewhere.
fn load_average() -> String {
    let load = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .unwrap_or(f64::NAN);
    f(load)
}

/// (all, idle) CPU time of the machine from /proc/stat, in ticks.
fn cpu_ticks() -> Option<(u64, u64)> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let v: Vec<u64> = stat
        .lines()
        .next()?
        .split_whitespace()
        .skip(1)
        .take(8)
        .map(|x| x.parse().ok())
        .collect::<Option<_>>()?;
    (v.len() == 8).then(|| (v.iter().sum(), v[3] + v[4]))
}

/// Cores' worth of other work over the next second, the bench idle meanwhile (as bench/load.py
/// measures it): beside a wall-clock figure, whether the machine was the bench's alone. NaN
/// where /proc/stat is not there.
fn busy_cores() -> f64 {
    let Some((t0, i0)) = cpu_ticks() else {
        return f64::NAN;
    };
    std::thread::sleep(std::time::Duration::from_secs(1));
    let Some((t1, i1)) = cpu_ticks() else {
        return f64::NAN;
    };
    let span = (t1 - t0) as f64;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
    if span > 0.0 {
        (span - (i1 - i0) as f64) / span * cores
    } else {
        f64::NAN
    }
}

/// Section 6: fmi3DoStep against fmi2DoStep at 1 ms and 0.1 ms, three runs pooled, medians
/// and their ratio; the target: the FMI 3.0 step within 5 % of the FMI 2.0 step.
fn fmi3_section(
    quick: bool,
    report: &mut String,
    targets: &mut Vec<(String, bool, String)>,
) -> String {
    let _ = writeln!(report, "\nFMI 3.0 against FMI 2.0 (plant, default FMUs, 2 modes, composite-law torque), DoStep per communication step, timed alternately, median [p90]:");
    let mut out = String::from("[");
    for (h, steps) in [(1e-3, 5000usize), (1e-4, 50_000)] {
        let steps = if quick { steps / 5 } else { steps };
        let (mut two, mut three) = (Vec::new(), Vec::new());
        for _ in 0..3 {
            let (a, b) = fmi2_vs_fmi3(h, steps);
            two.extend(a);
            three.extend(b);
        }
        let ((m2, p2), (m3, p3)) = (stats(&mut two), stats(&mut three));
        let ratio = m3 / m2;
        let _ = writeln!(
            report,
            "  h = {h:7.0e}: fmi2DoStep {:7.1} ns [{:7.1}], fmi3DoStep {:7.1} ns [{:7.1}], ratio {ratio:.3}",
            m2 * 1e9, p2 * 1e9, m3 * 1e9, p3 * 1e9
        );
        let _ = write!(
            out,
            "{{\"h\": {}, \"samples\": {}, \"fmi2_median\": {}, \"fmi3_median\": {}, \"fmi2_p90\": {}, \"fmi3_p90\": {}, \"ratio\": {}}},",
            f(h), two.len(), f(m2), f(m3), f(p2), f(p3), f(ratio)
        );
        if h == 1e-3 {
            targets.push((
                "fmi3DoStep median within 5 % of fmi2DoStep (1 ms, side by side)".into(),
                ratio <= 1.05,
                format!(
                    "{:.3} us against {:.3} us, ratio {ratio:.3}",
                    m3 * 1e6,
                    m2 * 1e6
                ),
            ));
        }
    }
    out.pop();
    out.push(']');
    out
}

/// The plant alone through the FMI functions: torque 1 N m held for 5 s, 50 steps of 0.1 s.
fn open_loop(rtol: f64) -> (f64, [f64; 6]) {
    let plant = paper_plant();
    assert_eq!(plant.setup(Some(rtol), 0.0, None), OK);
    assert_eq!(fmi2::fmi2EnterInitializationMode(plant.c), OK);
    assert_eq!(fmi2::fmi2ExitInitializationMode(plant.c), OK);
    let vr = fa::vr::TORQUE;
    let start = Instant::now();
    for i in 0..50 {
        let torque = 1.0;
        assert_eq!(fmi2SetReal(plant.c, &vr, 1, &torque), OK);
        assert_eq!(fmi2DoStep(plant.c, i as f64 * 0.1, 0.1, 1), OK);
    }
    let wall = start.elapsed().as_secs_f64();
    let mut y = [0.0; 6];
    assert_eq!(
        fmi2GetReal(plant.c, PLANT_MEASURED.as_ptr(), 6, y.as_mut_ptr()),
        OK
    );
    (wall, y)
}

/// The sweep's communication step: 0.2 ms for computed torque (stable up to 0.67 ms at J_h = 0,
/// more with joint inertia); for composite a fifth of 2 / fast_pole_max (the stable bound is
/// near 2 / fast pole: 6.3 us at 3.1e5 rad/s), at most 1 ms, a divisor of 1 ms.
fn sweep_step(j_h: f64, law: i32) -> f64 {
    if law == 1 {
        return 2e-4;
    }
    let c = Fmu::instantiate(ac::INTERFACE.guid).unwrap();
    assert_eq!(c.set_real(ac::vr::J_H, j_h), OK);
    c.initialize();
    let pole = c.get_real(ac::vr::FAST_POLE_MAX);
    let bound = 0.4 / pole;
    1e-3 / (1e-3 / bound).ceil()
}
