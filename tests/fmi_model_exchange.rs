//! Model Exchange through the exported C functions: the states and derivatives, an integrator
//! of our own driving the FMU against its Co-Simulation stepper, the exact directional
//! derivatives against central differences of independent evaluations, the Jacobian's
//! eigenvalues against the natural frequencies, and ModelStructure's dependencies against the
//! Jacobian's sparsity.

use flexarm_fmu::arm::{ArmMatrices, ArmParams};
use flexarm_fmu::control::eig::eigenvalues;
use flexarm_fmu::interface::{arm_controller, flexible_arm};
use flexarm_fmu::test_kit::fmi2::*;
use flexible_arm::vr;
use nalgebra::DMatrix;

const NX: usize = 6;
const X: [u32; NX] = flexible_arm::STATES;
const DER: [u32; NX] = flexible_arm::DERIVATIVES;
const OUTPUTS: [u32; 7] = [
    vr::TIP_X,
    vr::TIP_Y,
    vr::TIP_DEFLECTION,
    vr::ENERGY,
    vr::ANGULAR_MOMENTUM,
    vr::TIP_VELOCITY,
    vr::TIP_ACCELERATION,
];

/// An ME plant in Continuous-Time Mode with these parameters.
fn plant_me(model: i32, j_h: f64, torque: f64) -> Fmu {
    let fmu = Fmu::instantiate_me(flexible_arm::INTERFACE.guid).unwrap();
    assert_eq!(fmu.set_integer(vr::MODEL, model), OK);
    assert_eq!(fmu.set_real(vr::J_H, j_h), OK);
    fmu.start_continuous_time();
    assert_eq!(fmu.set_real(vr::TORQUE, torque), OK);
    fmu
}

/// A random state of the size the arm sees: angles, deflections of a few cm, fast spins.
fn random_state(rng: &mut Rng) -> [f64; NX] {
    [
        rng.sym(3.0),
        rng.sym(0.05),
        rng.sym(0.002),
        rng.sym(20.0),
        rng.sym(1.0),
        rng.sym(0.1),
    ]
}

#[test]
fn the_states_start_from_the_parameters_and_derivatives_follow() {
    let fmu = Fmu::instantiate_me(flexible_arm::INTERFACE.guid).unwrap();
    assert_eq!(fmu.set_real(vr::THETA_START, 0.3), OK);
    assert_eq!(fmu.set_real(vr::THETA_DOT_START, 2.0), OK);
    fmu.start_continuous_time();
    assert_eq!(fmu.states(NX), [0.3, 0.0, 0.0, 2.0, 0.0, 0.0]);
    let mut nominal = [0.0; NX];
    assert_eq!(
        fmi2GetNominalsOfContinuousStates(fmu.c, nominal.as_mut_ptr(), NX),
        OK
    );
    assert_eq!(nominal, [1.0, 1e-4, 1e-4, 1.0, 1e-4, 1e-4]);
    let x = [0.1, 0.01, -0.001, 3.0, 0.2, -0.05];
    assert_eq!(fmu.set_states(&x), OK);
    let dx = fmu.derivatives(NX);
    // der(q) = q': the first half of f is the velocity half of x.
    assert_eq!(&dx[..3], &x[3..]);
    // The der(...) variables read the same values; the states read as outputs.
    assert_eq!(fmu.reals(&DER), dx);
    assert_eq!(fmu.reals(&X), x);
}

/// Classical RK4 of our own over fmi2SetTime / fmi2SetContinuousStates / fmi2GetDerivatives,
/// against the FMU's own Co-Simulation stepper at a tight tolerance: two integrators, one model.
#[test]
fn an_own_integrator_over_model_exchange_reproduces_co_simulation() {
    for model in [1, 2] {
        let torque = |t: f64| if t < 0.25 { 3.0 } else { -1.0 };
        let me = plant_me(model, 2.0, torque(0.0));
        let h = 1e-4;
        let mut x = me.states(NX);
        let f = |t: f64, x: &[f64]| {
            assert_eq!(fmi2SetTime(me.c, t), OK);
            assert_eq!(me.set_states(x), OK);
            me.derivatives(NX)
        };
        for i in 0..5000 {
            let t = i as f64 * h;
            assert_eq!(me.set_real(vr::TORQUE, torque(t)), OK);
            let k1 = f(t, &x);
            let at = |k: &[f64], c: f64| -> Vec<f64> {
                x.iter().zip(k).map(|(a, b)| a + c * h * b).collect()
            };
            let k2 = f(t + h / 2.0, &at(&k1, 0.5));
            let k3 = f(t + h / 2.0, &at(&k2, 0.5));
            let k4 = f(t + h, &at(&k3, 1.0));
            for j in 0..NX {
                x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
            assert_eq!(me.set_states(&x), OK);
            let (mut enter, mut terminate) = (1, 1);
            assert_eq!(
                fmi2CompletedIntegratorStep(me.c, 1, &mut enter, &mut terminate),
                OK
            );
            assert_eq!((enter, terminate), (0, 0));
        }
        let cs = Fmu::instantiate(flexible_arm::INTERFACE.guid).unwrap();
        assert_eq!(cs.set_integer(vr::MODEL, model), OK);
        assert_eq!(cs.setup(Some(1e-11), 0.0, None), OK);
        assert_eq!(fmi2EnterInitializationMode(cs.c), OK);
        assert_eq!(fmi2ExitInitializationMode(cs.c), OK);
        for i in 0..500 {
            let t = i as f64 * 1e-3;
            assert_eq!(cs.set_real(vr::TORQUE, torque(t)), OK);
            assert_eq!(cs.step(t, 1e-3), OK);
        }
        let y = cs.reals(&X);
        for j in 0..NX {
            let scale = [1.0, 1e-2, 1e-4, 1.0, 1e-1, 1e-2][j];
            assert!(
                (x[j] - y[j]).abs() < 1e-7 * scale,
                "model {model}, state {j}: RK4 over ME {} vs CS {}",
                x[j],
                y[j]
            );
        }
        // ME's own outputs at that state agree with CS's.
        assert_eq!(me.set_states(&y), OK);
        assert_eq!(me.reals(&OUTPUTS), cs.reals(&OUTPUTS));
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

/// The derivatives and outputs at (x, T) by plain evaluation: the independent reference.
fn evaluate(fmu: &Fmu, x: &[f64], torque: f64) -> Vec<f64> {
    assert_eq!(fmu.set_states(x), OK);
    assert_eq!(fmu.set_real(vr::TORQUE, torque), OK);
    let mut v = fmu.derivatives(NX);
    v.extend(fmu.reals(&OUTPUTS));
    v
}

#[test]
fn directional_derivatives_match_central_differences() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut worst: f64 = 0.0;
    let unknowns: Vec<u32> = DER.iter().chain(&OUTPUTS).copied().collect();
    let knowns: Vec<u32> = X.iter().copied().chain([vr::TORQUE]).collect();
    for (model, options) in [(1, false), (2, false), (1, true), (2, true)] {
        for j_h in [2.0, 0.0] {
            let fmu = Fmu::instantiate_me(flexible_arm::INTERFACE.guid).unwrap();
            assert_eq!(fmu.set_integer(vr::MODEL, model), OK);
            assert_eq!(fmu.set_real(vr::J_H, j_h), OK);
            if options {
                assert_eq!(fmu.set_real(vr::G, 9.81), OK);
                assert_eq!(fmu.set_real(vr::ZETA_2, 0.05), OK);
                assert_eq!(fmi2SetBoolean(fmu.c, &vr::GEOMETRIC_STIFFENING, 1, &1), OK);
            }
            fmu.start_continuous_time();
            for _ in 0..20 {
                let x = random_state(&mut rng);
                let torque = rng.sym(10.0);
                // A random direction, each component at the scale of its variable.
                let scale = [1.0, 0.05, 0.002, 20.0, 1.0, 0.1, 10.0];
                let seed: Vec<f64> = scale.iter().map(|s| rng.sym(*s)).collect();
                assert_eq!(fmu.set_states(&x), OK);
                assert_eq!(fmu.set_real(vr::TORQUE, torque), OK);
                let exact = fmu.directional(&unknowns, &knowns, &seed);
                // Round-off, not truncation, limits the differences here (the tip acceleration
                // carries theta_dot^2 w(L) of a fast spin): 1e-5 of each variable's scale.
                let eps = 1e-5;
                let shifted = |s: f64| {
                    let xs: Vec<f64> = x.iter().zip(&seed).map(|(a, d)| a + s * d).collect();
                    evaluate(&fmu, &xs, torque + s * seed[6])
                };
                let (plus, minus) = (shifted(eps), shifted(-eps));
                let fd: Vec<f64> = plus
                    .iter()
                    .zip(&minus)
                    .map(|(p, m)| (p - m) / (2.0 * eps))
                    .collect();
                // Derivatives and outputs compared as one vector, each at its own scale.
                let groups = [
                    (0..NX, 0..NX),
                    (NX..NX + 5, NX..NX + 5),
                    (NX + 5..NX + 7, NX + 5..NX + 7),
                ];
                for (a, b) in groups {
                    let diff: Vec<f64> = exact[a.clone()]
                        .iter()
                        .zip(&fd[b])
                        .map(|(e, f)| e - f)
                        .collect();
                    let e = norm(&diff) / norm(&exact[a]).max(1e-300);
                    worst = worst.max(e);
                    assert!(
                        e < 1e-7,
                        "model {model}, options {options}, J_h {j_h}: relative error {e:e}"
                    );
                }
            }
        }
    }
    eprintln!("directional derivatives vs central differences: worst relative error {worst:e}");
}

/// A = df/dx column by column through fmi2GetDirectionalDerivative.
fn jacobian(fmu: &Fmu) -> DMatrix<f64> {
    let mut a = DMatrix::zeros(NX, NX);
    for k in 0..NX {
        let col = fmu.directional(&DER, &[X[k]], &[1.0]);
        for i in 0..NX {
            a[(i, k)] = col[i];
        }
    }
    a
}

#[test]
fn the_jacobian_at_rest_has_the_natural_frequencies_as_eigenvalues() {
    for (model, diagonal) in [(1, true), (2, false)] {
        for j_h in [2.0, 0.0] {
            let fmu = plant_me(model, j_h, 0.0);
            let mut lambda = eigenvalues(&jacobian(&fmu)).unwrap();
            lambda.sort_by(|p, q| p.im.total_cmp(&q.im));
            let omega = ArmMatrices::new(&ArmParams {
                j_h,
                ..ArmParams::paper()
            })
            .free_frequencies(diagonal);
            eprintln!(
                "model {model}, J_h = {j_h}: eigenvalues {lambda:?}, free frequencies {omega:?}"
            );
            // A double zero (the rigid mode), then +-i omega_j.
            for z in &lambda[2..4] {
                assert!(z.norm() < 1e-9 * omega[2], "{z}");
            }
            for j in 1..=2 {
                for (z, sign) in [(lambda[3 + j], 1.0), (lambda[2 - j], -1.0)] {
                    let e = (z.re.powi(2) + (z.im - sign * omega[j]).powi(2)).sqrt() / omega[j];
                    assert!(
                        e < 1e-9,
                        "model {model}, J_h {j_h}, mode {j}: {z} vs {}",
                        omega[j]
                    );
                }
            }
        }
    }
}

/// Every partial derivative that is not zero somewhere is listed in ModelStructure, and every
/// listed one is non-zero somewhere (for one of the `model` values and options).
#[test]
fn model_structure_dependencies_are_exact() {
    let mut rng = Rng(7);
    let knowns: Vec<u32> = X.iter().copied().chain([vr::TORQUE]).collect();
    let rows = flexible_arm::OUTPUT_DEPENDENCIES
        .iter()
        .chain(&flexible_arm::DERIVATIVE_DEPENDENCIES);
    for &(unknown, listed) in rows {
        let mut seen = vec![false; knowns.len()];
        let configurations = [
            (1, false, 0),
            (2, false, 0),
            (1, true, 0),
            (2, true, 0),
            (1, true, 1),
            (2, true, 1),
        ];
        for (model, options, clamped) in configurations {
            // The options (gravity, stiffening, damping) are fixed parameters too: theta enters
            // the accelerations only through gravity. The clamped hub's reaction torque is the
            // one output the torque reaches without the hub's motion.
            let fmu = Fmu::instantiate_me(flexible_arm::INTERFACE.guid).unwrap();
            assert_eq!(fmu.set_integer(vr::MODEL, model), OK);
            assert_eq!(fmi2SetBoolean(fmu.c, &vr::HUB_CLAMPED, 1, &clamped), OK);
            if options {
                assert_eq!(fmu.set_real(vr::G, 9.81), OK);
                assert_eq!(fmu.set_real(vr::ZETA_1, 0.02), OK);
                assert_eq!(fmi2SetBoolean(fmu.c, &vr::GEOMETRIC_STIFFENING, 1, &1), OK);
            }
            fmu.start_continuous_time();
            assert_eq!(fmu.set_real(vr::TORQUE, 1.0), OK);
            for _ in 0..5 {
                assert_eq!(fmu.set_states(&random_state(&mut rng)), OK);
                for (k, &known) in knowns.iter().enumerate() {
                    let d = fmu.directional(&[unknown], &[known], &[1.0])[0];
                    if d != 0.0 {
                        seen[k] = true;
                        assert!(
                            listed.contains(&known),
                            "vr {unknown} depends on vr {known} (d = {d}), not listed"
                        );
                    }
                }
            }
        }
        for &known in listed {
            let k = knowns.iter().position(|&v| v == known).unwrap();
            assert!(seen[k], "vr {unknown} lists vr {known}, never a dependency");
        }
    }
}

/// The controller's torque is linear in its inputs: central differences are exact to
/// round-off, in Co-Simulation and Model Exchange alike.
#[test]
fn the_controller_torque_derivatives_are_exact_in_both_interfaces() {
    use arm_controller::vr as c;
    let inputs = arm_controller::INPUTS;
    let mut rng = Rng(11);
    for fmu_type in [0, 1] {
        for law in [1, 2] {
            let fmu =
                Fmu::instantiate_with("ctl", fmu_type, arm_controller::INTERFACE.guid).unwrap();
            assert_eq!(fmu.set_integer(c::LAW, law), OK);
            if fmu_type == 0 {
                fmu.start_continuous_time();
            } else {
                fmu.initialize();
            }
            let u: Vec<f64> = inputs.iter().map(|_| rng.sym(1.0)).collect();
            let torque_at = |u: &[f64]| {
                assert_eq!(fmi2SetReal(fmu.c, inputs.as_ptr(), u.len(), u.as_ptr()), OK);
                fmu.get_real(c::TORQUE)
            };
            let t0 = torque_at(&u);
            for (k, &known) in inputs.iter().enumerate() {
                let mut up = u.clone();
                up[k] += 1.0;
                let fd = torque_at(&up) - t0;
                torque_at(&u);
                let exact = fmu.directional(&[c::TORQUE], &[known], &[1.0])[0];
                assert!(
                    (exact - fd).abs() <= 1e-9 * exact.abs().max(1.0),
                    "law {law}, input {k}: {exact} vs {fd}"
                );
                if law == 1 && k >= 5 {
                    assert_eq!(exact, 0.0, "computed torque ignores the deflections");
                }
            }
        }
    }
}

#[test]
fn model_exchange_rules_are_enforced_with_the_rule_named() {
    let fmu = plant_me(1, 2.0, 0.0);
    let mut x5 = [0.0; 5];
    assert_eq!(fmi2GetContinuousStates(fmu.c, x5.as_mut_ptr(), 5), ERROR);
    assert!(fmu
        .last_message()
        .contains("nx = 5, the modelDescription declares 6"));
    let fmu = plant_me(1, 2.0, 0.0);
    assert_eq!(fmi2SetTime(fmu.c, 0.5), OK);
    let (mut e, mut t) = (0, 0);
    assert_eq!(fmi2CompletedIntegratorStep(fmu.c, 1, &mut e, &mut t), OK);
    assert_eq!(fmi2SetTime(fmu.c, 0.4), ERROR);
    assert!(fmu
        .last_message()
        .contains("goes back before the last completed integrator step"));
    // A NaN state is discarded and changes nothing; the instance goes on.
    let fmu = plant_me(1, 2.0, 0.0);
    let before = fmu.states(NX);
    assert_eq!(
        fmu.set_states(&[0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0]),
        DISCARD
    );
    assert_eq!(fmu.states(NX), before);
    // A state the equations overflow at: the derivatives are a discard, not an error.
    assert_eq!(fmu.set_states(&[0.0, 0.0, 0.0, 1e200, 0.0, 0.0]), OK);
    let mut dx = [0.0; NX];
    assert_eq!(fmi2GetDerivatives(fmu.c, dx.as_mut_ptr(), NX), DISCARD);
    assert_eq!(fmu.set_states(&before), OK);
    assert_eq!(fmu.derivatives(NX), [0.0; NX]);
    // Co-Simulation functions belong to the other interface.
    assert_eq!(fmu.step(0.0, 1e-3), ERROR);
    assert!(fmu.last_message().contains("a Co-Simulation function"));
    // Parameters are fixed in Continuous-Time Mode; the torque input is not.
    let fmu = plant_me(1, 2.0, 0.0);
    assert_eq!(fmu.set_real(vr::J_H, 1.0), ERROR);
    let fmu = plant_me(1, 2.0, 0.0);
    assert_eq!(fmu.set_real(vr::TORQUE, 1.0), OK);
    // Knowns are states, inputs and time; unknowns derivatives, outputs and locals.
    let mut out = [0.0];
    let bad = [
        (
            vr::TIP_X,
            vr::J_H,
            "known J_h must be a continuous state, an input or time",
        ),
        (
            vr::J_H,
            vr::TORQUE,
            "unknown J_h must be a state derivative, an output or a local",
        ),
    ];
    for (unknown, known, why) in bad {
        let fmu = plant_me(1, 2.0, 0.0);
        assert_eq!(
            fmi2GetDirectionalDerivative(fmu.c, &unknown, 1, &known, 1, &1.0, out.as_mut_ptr()),
            ERROR
        );
        assert!(fmu.last_message().contains(why), "{}", fmu.last_message());
    }
    // Co-Simulation's Step Mode has the same unknowns and knowns (2.1.9: Derivatives present):
    // the linearization at a communication point equals Model Exchange's at that state.
    let cs = Fmu::instantiate(flexible_arm::INTERFACE.guid).unwrap();
    assert_eq!(cs.set_integer(vr::MODEL, 1), OK); // the same equations as `me` (the default is 2)
    cs.initialize();
    assert_eq!(cs.set_real(vr::TORQUE, 2.0), OK);
    assert_eq!(cs.step(0.0, 0.1), OK);
    let x = cs.reals(&X);
    let me = plant_me(1, 2.0, 2.0);
    assert_eq!(me.set_states(&x), OK);
    let knowns: Vec<u32> = X.iter().copied().chain([vr::TORQUE, vr::TIME]).collect();
    let seed = [0.3, -1.0, 2.0, 0.5, 0.1, -0.2, 1.5, 7.0];
    let unknowns: Vec<u32> = DER.iter().chain(&OUTPUTS).copied().collect();
    assert_eq!(
        cs.directional(&unknowns, &knowns, &seed),
        me.directional(&unknowns, &knowns, &seed)
    );
    // Event Mode and back; the event iteration ends at once.
    let fmu = plant_me(1, 2.0, 0.0);
    assert_eq!(fmi2EnterEventMode(fmu.c), OK);
    let mut info = Fmi2EventInfo {
        new_discrete_states_needed: 1,
        terminate_simulation: 1,
        nominals_of_continuous_states_changed: 1,
        values_of_continuous_states_changed: 1,
        next_event_time_defined: 1,
        next_event_time: 1.0,
    };
    assert_eq!(fmi2NewDiscreteStates(fmu.c, &mut info), OK);
    assert_eq!(
        [
            info.new_discrete_states_needed,
            info.terminate_simulation,
            info.nominals_of_continuous_states_changed,
            info.values_of_continuous_states_changed,
            info.next_event_time_defined
        ],
        [0; 5]
    );
    assert_eq!(fmi2EnterContinuousTimeMode(fmu.c), OK);
    assert_eq!(fmi2GetEventIndicators(fmu.c, std::ptr::null_mut(), 0), OK);
    assert_eq!(fmi2Terminate(fmu.c), OK);
}

/// Regression: a finite state or seed that overflows the equations must not give NaN or
/// infinity with fmi2OK: fmi2Discard, with the value written and the instance usable.
#[test]
fn results_that_overflow_are_discarded_not_ok() {
    let fmu = plant_me(2, 2.0, 0.0);
    let mut out = [0.0];
    assert_eq!(
        fmi2GetDirectionalDerivative(fmu.c, &DER[4], 1, &X[1], 1, &1.797e308, out.as_mut_ptr()),
        DISCARD
    );
    assert!(out[0].is_infinite());
    assert_eq!(fmu.set_states(&[8.99e307; NX]), OK);
    let mut energy = 0.0;
    assert_eq!(fmi2GetReal(fmu.c, &vr::ENERGY, 1, &mut energy), DISCARD);
    assert_eq!(
        fmi2GetDirectionalDerivative(fmu.c, &DER[3], 1, &X[3], 1, &0.0, out.as_mut_ptr()),
        DISCARD
    );
    // Back in range, everything is fine again.
    assert_eq!(fmu.set_states(&[0.0; NX]), OK);
    assert_eq!(fmu.get_real(vr::ENERGY), 0.0);
}

/// Four rules at once: fmi2SetTime past stopTime (2.1.6, relaxed for
/// fmpy), a state set
/// by fmi2SetReal in Continuous-Time Mode (3.2.3 cell 5, FMI 2.0.1), the directional derivative
/// in Initialization Mode with its own knowns (2.1.9), and a state saved in Error that
/// deserializes again.
#[test]
fn stop_time_states_by_set_real_initialization_derivatives_error_states() {
    // fmi2SetTime beyond a defined stop time: 2.1.6 calls it an error, but fmpy's CVode steps past
    // the end and interpolates back (a CI run of tests/python/test_model_exchange.py failed on
    // exactly this), so it is accepted with a warning in the logStatusWarning category.
    let fmu = Fmu::instantiate_me(flexible_arm::INTERFACE.guid).unwrap();
    assert_eq!(fmu.setup(None, 0.0, Some(1.0)), OK);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), OK);
    let mut info = Fmi2EventInfo::default();
    assert_eq!(fmi2NewDiscreteStates(fmu.c, &mut info), OK);
    assert_eq!(fmi2EnterContinuousTimeMode(fmu.c), OK);
    assert_eq!(fmi2SetTime(fmu.c, 1.0), OK);
    let warnings = c"logStatusWarning";
    assert_eq!(
        fmi2SetDebugLogging(fmu.c, 1, 1, [warnings.as_ptr()].as_ptr()),
        OK
    );
    assert_eq!(fmi2SetTime(fmu.c, 1.0001), OK);
    assert!(fmu.last_message().contains("is past stopTime = 1"));
    assert_eq!(fmu.derivatives(NX).len(), NX);

    // A state set through fmi2SetReal is the state fmi2GetContinuousStates reads.
    let fmu = plant_me(1, 2.0, 0.0);
    let both = [vr::THETA, vr::TORQUE];
    assert_eq!(
        fmi2SetReal(fmu.c, both.as_ptr(), 2, [0.5, 3.0].as_ptr()),
        OK
    );
    assert_eq!(fmu.states(NX)[0], 0.5);
    assert_eq!(fmu.get_real(vr::TORQUE), 3.0);
    assert_eq!(fmu.set_real(vr::THETA_DOT, f64::NAN), DISCARD);
    assert_eq!(fmu.states(NX)[3], 0.0);

    // Initialization Mode: d theta / d theta_start = 1, and der(theta) = theta_dot follows
    // theta_dot_start; parameters other than the start values are refused by name.
    let fmu = Fmu::instantiate_me(flexible_arm::INTERFACE.guid).unwrap();
    assert_eq!(fmu.setup(None, 0.0, None), OK);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    let starts = [vr::THETA_START, vr::THETA_DOT_START];
    let got = fmu.directional(&[vr::THETA, DER[0], vr::THETA_DOT], &starts, &[1.0, 2.0]);
    assert_eq!(got, [1.0, 2.0, 2.0]);
    let mut out = [0.0];
    assert_eq!(
        fmi2GetDirectionalDerivative(
            fmu.c,
            &vr::TIP_X,
            1,
            &vr::THETA_DOT,
            1,
            &1.0,
            out.as_mut_ptr()
        ),
        ERROR
    );
    assert!(fmu.last_message().contains("the states are unknowns there"));

    // An FMU state taken in the Error state serializes and reads back.
    let cs = Fmu::instantiate(flexible_arm::INTERFACE.guid).unwrap();
    cs.initialize();
    assert_eq!(cs.set_real(vr::J_H, 1.0), ERROR);
    let mut h = std::ptr::null_mut();
    assert_eq!(fmi2GetFMUstate(cs.c, &mut h), OK);
    let mut size = 0;
    assert_eq!(fmi2SerializedFMUstateSize(cs.c, h, &mut size), OK);
    let mut bytes = vec![0 as libc::c_char; size];
    assert_eq!(fmi2SerializeFMUstate(cs.c, h, bytes.as_mut_ptr(), size), OK);
    let mut back = std::ptr::null_mut();
    assert_eq!(
        fmi2DeSerializeFMUstate(cs.c, bytes.as_ptr(), size, &mut back),
        OK,
        "{:?}",
        cs.messages()
    );
}
