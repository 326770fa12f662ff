use super::*;
use crate::arm::{ArmMatrices, ArmParams};
use crate::control::composite::SingularPerturbation;

fn mat(rows: usize, cols: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(rows, cols, v)
}

fn relative_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let s = b * r.clone().try_inverse().unwrap() * b.transpose();
    residual(a, &s, q, p).norm() / q.norm()
}

fn assert_no_stabilizing_solution(result: Result<Lqr, CareError>) {
    match result {
        Err(CareError::NoStabilizingSolution { detail }) => assert!(!detail.is_empty()),
        other => panic!("expected NoStabilizingSolution, got {other:?}"),
    }
}

/// Scalar: 2 a p - b^2 p^2 / r + q = 0, stabilizing root p = r (a + sqrt(a^2 + b^2 q / r)) / b^2,
/// closed loop a - b^2 p / r = -sqrt(a^2 + b^2 q / r).
#[test]
fn scalar_matches_the_closed_form() {
    for (a, b, q, r) in [
        (1.0, 1.0, 1.0, 1.0),
        (-2.0, 0.5, 3.0, 0.1),
        (5.0, 2.0, 0.0, 4.0),
        (0.0, 1.0, 30.0, 5.0),
    ] {
        let design = lqr(
            &mat(1, 1, &[a]),
            &mat(1, 1, &[b]),
            &mat(1, 1, &[q]),
            &mat(1, 1, &[r]),
        )
        .unwrap();
        let root = (a * a + b * b * q / r).sqrt();
        let p = r * (a + root) / (b * b);
        assert!(
            (design.p[(0, 0)] - p).abs() <= 1e-13 * p.abs().max(1.0),
            "{a} {b} {q} {r}: {}",
            design.p
        );
        assert!((design.gain[(0, 0)] - b * p / r).abs() <= 1e-12 * (b * p / r).abs().max(1.0));
        let pole = design.closed_loop_eigenvalues[0];
        assert!(
            (pole.re + root).abs() < 1e-12 * root && pole.im == 0.0,
            "{pole}"
        );
    }
}

/// x'' = u, Q = I, R = 1: P = [[sqrt3, 1], [1, sqrt3]], G = [1, sqrt3], poles -sqrt3/2 +- i/2.
#[test]
fn double_integrator_matches_the_closed_form() {
    let a = mat(2, 2, &[0.0, 1.0, 0.0, 0.0]);
    let b = mat(2, 1, &[0.0, 1.0]);
    let design = lqr(&a, &b, &DMatrix::identity(2, 2), &mat(1, 1, &[1.0])).unwrap();
    let s3 = 3f64.sqrt();
    let want = mat(2, 2, &[s3, 1.0, 1.0, s3]);
    assert!((&design.p - &want).amax() < 1e-13, "{}", design.p);
    assert!((&design.gain - mat(1, 2, &[1.0, s3])).amax() < 1e-13);
    for pole in &design.closed_loop_eigenvalues {
        assert!(
            (pole.re + s3 / 2.0).abs() < 1e-12 && (pole.im.abs() - 0.5).abs() < 1e-12,
            "{pole}"
        );
    }
}

/// With J_h = 2 the residual reaches 1e-10 ||Q||. With J_h = 0 the fast pair is stiff
/// (|A - S P| ~ 1e5, a pole at -1.9e4), and no floating-point P gets below
/// eps ||P|| ||A - S P||: a one-ulp change of P moves the residual by that much. There the test
/// holds the residual to that floor instead, which Newton-Kleinman provably cannot beat.
#[test]
fn papers_fast_system_is_solved_to_rounding() {
    for j_h in [2.0, 0.0] {
        let params = ArmParams {
            j_h,
            ..ArmParams::paper()
        };
        let sp = SingularPerturbation::new(&ArmMatrices::new(&params)).unwrap();
        let q = DMatrix::identity(4, 4) * 30.0;
        let r = mat(1, 1, &[5.0]);
        let design = lqr(&sp.a_fast, &sp.b_fast, &q, &r).unwrap();
        let rel = relative_residual(&sp.a_fast, &sp.b_fast, &q, &r, &design.p);
        let closed = &sp.a_fast - &sp.b_fast * &design.gain;
        let floor = f64::EPSILON * design.p.norm() * closed.norm() / q.norm();
        if j_h > 0.0 {
            assert!(rel < 1e-10, "J_h = {j_h}: residual {rel:e}");
        } else {
            assert!(
                rel < 10.0 * floor,
                "J_h = {j_h}: residual {rel:e}, floor {floor:e}"
            );
        }
        assert_eq!(design.p, design.p.transpose());
        assert!(design.closed_loop_eigenvalues.iter().all(|l| l.re < 0.0));
        assert!(design.p.clone().cholesky().is_some(), "P > 0 when Q > 0");
    }
}

/// Deterministic entries in [-1, 1) with no structure (an LCG), so the test system is generic.
fn pseudo_random(rows: usize, cols: usize, seed: u64) -> DMatrix<f64> {
    let mut state = seed;
    DMatrix::from_fn(rows, cols, |_, _| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    })
}

/// A generic system (unstable, two inputs, rank-deficient Q with (Q, A) detectable): the
/// solution is the stabilizing one and every check agrees.
#[test]
fn general_system_gives_a_stabilizing_solution() {
    let n = 6;
    let a = pseudo_random(n, n, 1) + DMatrix::identity(n, n) * 0.5;
    let b = pseudo_random(n, 2, 2);
    let c = pseudo_random(2, n, 3);
    let q = c.transpose() * &c;
    let r = mat(2, 2, &[2.0, 0.5, 0.5, 1.0]);
    assert!(
        eig::eigenvalues(&a).unwrap().iter().any(|l| l.re > 0.0),
        "the test wants an unstable A"
    );
    let design = lqr(&a, &b, &q, &r).unwrap();
    let rel = relative_residual(&a, &b, &q, &r, &design.p);
    let closed = &a - &b * &design.gain;
    // P ~ 1e3 here (a weakly stabilizable draw): the floor eps ||P|| ||A - B G|| is what counts.
    let floor = f64::EPSILON * design.p.norm() * closed.norm() / q.norm();
    assert!(rel < 10.0 * floor, "residual {rel:e}, floor {floor:e}");
    let eig = eig::eigenvalues(&closed).unwrap();
    assert!(eig.iter().all(|l| l.re < 0.0), "{eig:?}");
    assert!((&design.p - design.p.transpose()).amax() == 0.0);
    assert!(min_symmetric_eigenvalue(&design.p).unwrap() > -1e-10);
}

/// The rank-2 matrix 0.3 I + sin(7 i + 3 j) has 0.3 four times over: two inputs cannot move a
/// four-dimensional eigenspace, so (A, B) is not stabilizable whatever B is.
#[test]
fn repeated_unstable_eigenvalue_beyond_the_input_count_is_refused() {
    let n = 6;
    let a = DMatrix::from_fn(n, n, |i, j| {
        ((i * 7 + j * 3) as f64).sin() + if i == j { 0.3 } else { 0.0 }
    });
    let b = pseudo_random(n, 2, 2);
    assert_no_stabilizing_solution(lqr(
        &a,
        &b,
        &DMatrix::identity(n, n),
        &DMatrix::identity(2, 2),
    ));
}

#[test]
fn lyapunov_solves_its_equation() {
    let a = mat(3, 3, &[-1.0, 2.0, 0.0, -3.0, -0.5, 1.0, 0.2, 0.0, -4.0]);
    let c = mat(3, 3, &[2.0, 0.3, -0.1, 0.3, 1.0, 0.0, -0.1, 0.0, 0.5]);
    let x = lyapunov(&a, &c).unwrap();
    let res = a.transpose() * &x + &x * &a + &c;
    assert!(res.amax() < 1e-13 * c.amax(), "{res}");
}

#[test]
fn unstabilizable_pair_is_refused() {
    // No input at all, unstable mode.
    assert_no_stabilizing_solution(lqr(
        &mat(1, 1, &[1.0]),
        &mat(1, 1, &[0.0]),
        &mat(1, 1, &[1.0]),
        &mat(1, 1, &[1.0]),
    ));
    // The unstable mode is uncontrollable; the stable one is not.
    let a = mat(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    let b = mat(2, 1, &[0.0, 1.0]);
    assert_no_stabilizing_solution(lqr(&a, &b, &DMatrix::identity(2, 2), &mat(1, 1, &[1.0])));
    // An undamped oscillator without input: the Hamiltonian has eigenvalues +-i.
    let a = mat(2, 2, &[0.0, 1.0, -1.0, 0.0]);
    assert_no_stabilizing_solution(lqr(
        &a,
        &DMatrix::zeros(2, 1),
        &DMatrix::identity(2, 2),
        &mat(1, 1, &[1.0]),
    ));
}

#[test]
fn undetectable_mode_on_the_axis_is_refused() {
    // x' = u with Q = 0: the optimum u = 0 leaves the pole at 0, so no stabilizing solution.
    assert_no_stabilizing_solution(lqr(
        &mat(1, 1, &[0.0]),
        &mat(1, 1, &[1.0]),
        &mat(1, 1, &[0.0]),
        &mat(1, 1, &[1.0]),
    ));
}

#[test]
fn bad_inputs_are_named() {
    let one = mat(1, 1, &[1.0]);
    let nan = mat(1, 1, &[f64::NAN]);
    let inf = mat(1, 1, &[f64::INFINITY]);
    assert_eq!(
        lqr(&nan, &one, &one, &one).unwrap_err(),
        CareError::NonFinite { matrix: "A" }
    );
    assert_eq!(
        lqr(&one, &one, &inf, &one).unwrap_err(),
        CareError::NonFinite { matrix: "Q" }
    );
    let err = lqr(&one, &mat(2, 1, &[1.0, 1.0]), &one, &one).unwrap_err();
    assert!(
        matches!(err, CareError::DimensionMismatch { matrix: "B", .. }),
        "{err}"
    );
    let err = lqr(&one, &one, &one, &DMatrix::identity(2, 2)).unwrap_err();
    assert!(
        matches!(err, CareError::DimensionMismatch { matrix: "R", .. }),
        "{err}"
    );
    let err = lqr(&one, &DMatrix::zeros(1, 0), &one, &DMatrix::zeros(0, 0)).unwrap_err();
    assert!(
        matches!(err, CareError::DimensionMismatch { matrix: "B", .. }),
        "{err}"
    );
    let err = lqr(&one, &one, &one, &mat(1, 1, &[0.0])).unwrap_err();
    assert!(
        matches!(err, CareError::RNotPositiveDefinite { .. }),
        "{err}"
    );
    let r = mat(2, 2, &[1.0, 0.5, 0.0, 1.0]);
    let err = lqr(&one, &mat(1, 2, &[1.0, 1.0]), &one, &r).unwrap_err();
    assert!(
        matches!(err, CareError::RNotPositiveDefinite { .. }),
        "{err}"
    );
    let q = mat(2, 2, &[1.0, 2.0, 2.0, 1.0]);
    let err = lqr(
        &DMatrix::identity(2, 2),
        &DMatrix::identity(2, 2),
        &q,
        &DMatrix::identity(2, 2),
    )
    .unwrap_err();
    assert!(
        matches!(err, CareError::QNotPositiveSemidefinite { .. }),
        "{err}"
    );
    assert!(err.to_string().contains("positive semidefinite"), "{err}");
}
