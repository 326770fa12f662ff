use super::*;
use crate::arm::{ArmDynamics, ArmParams, ModelVariant};
use crate::integrator::OdeSystem;

fn arm(j_h: f64) -> ArmParams {
    ArmParams {
        j_h,
        ..ArmParams::paper()
    }
}

fn design(j_h: f64) -> CompositeDesign {
    CompositeDesign::new(&ArmMatrices::new(&arm(j_h)), &ControlParams::paper()).unwrap()
}

fn design_error(params: ControlParams) -> DesignError {
    CompositeDesign::new(&ArmMatrices::new(&ArmParams::paper()), &params).unwrap_err()
}

/// Section 4 prints k_pf, k_vf for both arms; every entry must come out within 1%.
#[test]
fn fast_gains_are_the_papers() {
    let printed = [
        (2.0, [-0.1772, -2.8513], [-2.9389, -2.4436]),
        (0.0, [-0.4380, -17.6052], [-2.9425, -2.0143]),
    ];
    for (j_h, k_pf, k_vf) in printed {
        let d = design(j_h);
        let got = d.k_pf.iter().chain(&d.k_vf);
        for (g, p) in got.zip(k_pf.iter().chain(&k_vf)) {
            assert!(
                (g - p).abs() <= 0.01 * p.abs(),
                "J_h = {j_h}: got {:?} {:?}",
                d.k_pf,
                d.k_vf
            );
        }
        assert_eq!(d.fast_eigenvalues.len(), 4);
        assert!(
            d.fast_eigenvalues.iter().all(|l| l.re < 0.0),
            "{:?}",
            d.fast_eigenvalues
        );
    }
}

/// An independent check of the scaling: the same optimum from the LQR of (16) written in the
/// unscaled elastic forces' own time t, where B = [[0], [K H21]] and A = [[0, I], [-K H22, 0]]
/// with states (zeta, d zeta/dt) and the weight on d zeta/dt set to mu q so the cost is the
/// paper's in eta2 = epsilon d zeta/dt. The gains must match after eta2 = epsilon * zeta_dot.
#[test]
fn the_fast_design_is_time_scale_consistent() {
    let mats = ArmMatrices::new(&arm(2.0));
    let sp = SingularPerturbation::new(&mats).unwrap();
    let d = design(2.0);
    let n = sp.h21.len();
    // In t, d/dt = (1/epsilon) d/dtau, so A_t = T^-1 A_f T / epsilon with T = diag(I, epsilon I).
    let mut a_t = DMatrix::zeros(2 * n, 2 * n);
    let mut b_t = DMatrix::zeros(2 * n, 1);
    for i in 0..n {
        a_t[(i, n + i)] = 1.0;
        for j in 0..n {
            a_t[(n + i, j)] = -sp.spring_constants[i] * sp.h22[(i, j)];
        }
        b_t[(n + i, 0)] = sp.spring_constants[i] * sp.h21[i];
    }
    let mut q = DMatrix::identity(2 * n, 2 * n) * 30.0;
    for i in n..2 * n {
        q[(i, i)] *= sp.mu;
    }
    // The cost integral in t is epsilon times the one in tau: scale both weights alike.
    let r = DMatrix::from_element(1, 1, 5.0);
    let lqr_t = lqr(&a_t, &b_t, &(q / sp.epsilon), &(r / sp.epsilon)).unwrap();
    for i in 0..n {
        assert!((lqr_t.gain[(0, i)] - d.k_pf[i]).abs() < 1e-8 * d.k_pf[i].abs().max(1.0));
        let k_vf_t = lqr_t.gain[(0, n + i)] / sp.epsilon;
        assert!(
            (k_vf_t - d.k_vf[i]).abs() < 1e-8 * d.k_vf[i].abs().max(1.0),
            "{k_vf_t} {}",
            d.k_vf[i]
        );
    }
}

#[test]
fn at_rest_on_the_reference_both_laws_are_silent() {
    let d = design(2.0);
    let theta = 0.7;
    let reference = Reference {
        theta,
        theta_dot: 0.0,
        theta_ddot: 0.0,
    };
    let state = ArmMeasurement {
        theta,
        theta_dot: 0.0,
        delta: &[0.0; 2],
        delta_dot: &[0.0; 2],
    };
    assert_eq!(d.computed_torque(reference, &state), 0.0);
    assert_eq!(d.composite(reference, &state), Ok(0.0));
}

#[test]
fn computed_torque_is_the_rigid_pd_law() {
    let d = design(2.0);
    let reference = Reference {
        theta: 1.0,
        theta_dot: 0.5,
        theta_ddot: -0.25,
    };
    let state = ArmMeasurement {
        theta: 0.2,
        theta_dot: 0.1,
        delta: &[0.01, -0.001],
        delta_dot: &[0.0; 2],
    };
    let want = d.m11 * (-0.25 + 8.0 * 0.4 + 16.0 * 0.8);
    assert!((d.computed_torque(reference, &state) - want).abs() < 1e-13 * want.abs());
}

/// On the quasi-steady manifold (eta1 = eta2 = 0) the fast control has nothing to correct.
#[test]
fn composite_equals_computed_torque_on_the_slow_manifold() {
    let d = design(2.0);
    let reference = Reference {
        theta: 1.5,
        theta_dot: 0.3,
        theta_ddot: 0.1,
    };
    let (theta, theta_dot) = (0.4, 0.2);
    let probe = ArmMeasurement {
        theta,
        theta_dot,
        delta: &[0.0; 2],
        delta_dot: &[0.0; 2],
    };
    let t_bar = d.computed_torque(reference, &probe);
    assert!(t_bar.abs() > 1.0);
    let mut delta_bar = [0.0; 2];
    d.quasi_steady_deflection(t_bar, &probe, &mut delta_bar)
        .unwrap();
    let state = ArmMeasurement {
        theta,
        theta_dot,
        delta: &delta_bar,
        delta_dot: &[0.0; 2],
    };
    let t = d.composite(reference, &state).unwrap();
    assert!((t - t_bar).abs() < 1e-12 * t_bar.abs(), "{t} vs {t_bar}");
    // Off the manifold it does act, with the sign the gains say.
    let bent = [delta_bar[0] + 1e-3, delta_bar[1]];
    let state = ArmMeasurement {
        delta: &bent,
        ..state
    };
    let t_f = d.composite(reference, &state).unwrap() - t_bar;
    let want = -d.k_pf[0] * d.spring_constants[0] * 1e-3;
    assert!((t_f - want).abs() < 1e-9 * want.abs(), "{t_f} vs {want}");
}

/// zeta_bar (9) is the elastic force that balances T_bar: in the plant's own equations (4b), with
/// delta = delta_bar and no rates, the modal accelerations vanish and the hub accelerates as the
/// rigid arm (13), theta'' = T_bar / M11, by (11).
#[test]
fn quasi_steady_deflection_is_the_static_balance() {
    for j_h in [2.0, 0.0] {
        let d = design(j_h);
        let mut plant = ArmDynamics::new(&arm(j_h), ModelVariant::Paper).unwrap();
        let t_bar = 2.5;
        let mut delta_bar = [0.0; 2];
        let rest = ArmMeasurement {
            theta: 0.3,
            theta_dot: 0.0,
            delta: &[0.0; 2],
            delta_dot: &[0.0; 2],
        };
        d.quasi_steady_deflection(t_bar, &rest, &mut delta_bar)
            .unwrap();
        plant.torque = t_bar;
        let y = [0.3, delta_bar[0], delta_bar[1], 0.0, 0.0, 0.0];
        let mut dy = [0.0; 6];
        plant.rhs(&y, &mut dy);
        let scale = t_bar / d.m11;
        assert!(
            (dy[3] - scale).abs() < 1e-12 * scale,
            "J_h = {j_h}: {} vs {scale}",
            dy[3]
        );
        // Each modal acceleration is a difference of terms of size H22 K delta_bar.
        assert!(
            dy[4].abs() < 1e-11 && dy[5].abs() < 1e-11,
            "J_h = {j_h}: {dy:?}"
        );
        let undeflected = [0.3, 0.0, 0.0, 0.0, 0.0, 0.0];
        plant.rhs(&undeflected, &mut dy);
        assert!(
            dy[4].abs() > 1e-3,
            "without the deflection the modes do accelerate: {dy:?}"
        );
    }
}

/// The paper's claim for J_h = 2 in miniature: after a deflected start the composite law damps
/// the beam, computed torque barely does. RK4 at h = 0.1 ms, torque held over 1 ms periods.
#[test]
fn composite_damps_the_beam_in_closed_loop() {
    let d = design(2.0);
    let mut plant = ArmDynamics::new(&ArmParams::paper(), ModelVariant::Paper).unwrap();
    let energy_after = |plant: &mut ArmDynamics, composite: bool| {
        let mut y = vec![0.0, 0.01, 0.0, 0.0, 0.0, 0.0];
        let initial = plant.energy(&y);
        let h = 1e-4;
        let reference = Reference::default();
        let mut k = [vec![0.0; 6], vec![0.0; 6], vec![0.0; 6], vec![0.0; 6]];
        for step in 0..20_000 {
            if step % 10 == 0 {
                let state = ArmMeasurement {
                    theta: y[0],
                    theta_dot: y[3],
                    delta: &y[1..3],
                    delta_dot: &y[4..6],
                };
                plant.torque = if composite {
                    d.composite(reference, &state).unwrap()
                } else {
                    d.computed_torque(reference, &state)
                };
            }
            plant.rhs(&y, &mut k[0]);
            let stage = |y: &[f64], k: &[f64], c: f64| -> Vec<f64> {
                y.iter().zip(k).map(|(a, b)| a + c * b).collect()
            };
            plant.rhs(&stage(&y, &k[0], h / 2.0), &mut k[1]);
            plant.rhs(&stage(&y, &k[1], h / 2.0), &mut k[2]);
            plant.rhs(&stage(&y, &k[2], h), &mut k[3]);
            for i in 0..6 {
                y[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
            }
        }
        plant.energy(&y) / initial
    };
    let composite = energy_after(&mut plant, true);
    let computed = energy_after(&mut plant, false);
    assert!(
        composite < 1e-3,
        "composite leaves {composite:e} of the energy after 2 s"
    );
    assert!(
        computed > 10.0 * composite,
        "computed torque {computed:e} vs composite {composite:e}"
    );
}

#[test]
fn bad_tuning_is_refused_with_the_reason() {
    let paper = ControlParams::paper();
    let err = design_error(ControlParams { q: 0.0, ..paper });
    assert_eq!(
        err,
        DesignError::InvalidWeight {
            name: "q",
            value: 0.0
        }
    );
    assert!(err.to_string().contains("q = 0"), "{err}");
    let err = design_error(ControlParams { r: -1.0, ..paper });
    assert_eq!(
        err,
        DesignError::InvalidWeight {
            name: "r",
            value: -1.0
        }
    );
    let err = design_error(ControlParams { k_v: 0.0, ..paper });
    assert!(
        matches!(err, DesignError::UnstableRigidLoop { .. }),
        "{err}"
    );
    assert!(
        err.to_string().contains("not asymptotically stable"),
        "{err}"
    );
    let err = design_error(ControlParams {
        k_p: f64::NAN,
        ..paper
    });
    assert!(
        matches!(err, DesignError::UnstableRigidLoop { .. }),
        "{err}"
    );
    let err = design_error(ControlParams {
        q: f64::NAN,
        ..paper
    });
    assert!(
        matches!(err, DesignError::InvalidWeight { name: "q", .. }),
        "{err}"
    );
    let err = design_error(ControlParams {
        r: f64::INFINITY,
        ..paper
    });
    assert!(
        matches!(err, DesignError::InvalidWeight { name: "r", .. }),
        "{err}"
    );
}

/// A beam with no coupling to the hub (H21 = 0) cannot be damped by the hub torque.
#[test]
fn an_uncontrollable_beam_is_refused() {
    let mut mats = ArmMatrices::new(&ArmParams::paper());
    for j in 1..3 {
        mats.mass[(0, j)] = 0.0;
        mats.mass[(j, 0)] = 0.0;
    }
    let err = CompositeDesign::new(&mats, &ControlParams::paper()).unwrap_err();
    assert!(matches!(err, DesignError::FastNotStabilizable(_)), "{err}");
    assert!(err.to_string().contains("not stabilizable"), "{err}");
}

// The physics options against the design; the default design against its recorded bits.
mod default_bits;
mod options;
