//! The continuous algebraic Riccati equation A^T P + P A - P S P + Q = 0, S = B R^-1 B^T, and
//! the LQR gain built on it: the paper designs its fast control (20) as an optimal regulator of
//! the boundary layer (16), and an FMU cannot call out to a numerical library to get it.
//!
//! Method: the matrix sign function of the Hamiltonian H = [[A, -S], [-Q, -A^T]] (scaled Newton
//! iteration) yields the stable invariant subspace, whose graph [I; P] is the stabilizing
//! solution; Newton-Kleinman steps then polish P to a residual at rounding level. Both need
//! only LU factorizations; the eigenvalue, SVD and symmetric-eigen checks around them are
//! bounded in iterations, so a design either succeeds or says why, it never hangs an FMU.

use super::eig;
use nalgebra::{Complex, DMatrix, SymmetricEigen};
use std::fmt;

/// Why no stabilizing solution was returned.
#[derive(Debug, Clone, PartialEq)]
pub enum CareError {
    DimensionMismatch {
        matrix: &'static str,
        expected: (usize, usize),
        found: (usize, usize),
    },
    NonFinite {
        matrix: &'static str,
    },
    RNotPositiveDefinite {
        detail: String,
    },
    QNotPositiveSemidefinite {
        detail: String,
    },
    /// (A, B) is not stabilizable or (Q, A) has an unobservable mode on the imaginary axis: H then
    /// has eigenvalues on the axis, or its stable subspace is not the graph of a matrix.
    NoStabilizingSolution {
        detail: String,
    },
    NotConverged {
        what: &'static str,
        iterations: usize,
    },
}

impl fmt::Display for CareError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CareError::DimensionMismatch {
                matrix,
                expected,
                found,
            } => write!(
                f,
                "Riccati equation: {matrix} is {}x{}, expected {}x{}",
                found.0, found.1, expected.0, expected.1
            ),
            CareError::NonFinite { matrix } => {
                write!(f, "Riccati equation: {matrix} has a NaN or infinite entry")
            }
            CareError::RNotPositiveDefinite { detail } => {
                write!(
                    f,
                    "Riccati equation: R must be symmetric positive definite ({detail})"
                )
            }
            CareError::QNotPositiveSemidefinite { detail } => write!(
                f,
                "Riccati equation: Q must be symmetric positive semidefinite ({detail})"
            ),
            CareError::NoStabilizingSolution { detail } => write!(
                f,
                "Riccati equation has no stabilizing solution: (A, B) is not stabilizable or \
                 (Q, A) is not detectable ({detail})"
            ),
            CareError::NotConverged { what, iterations } => {
                write!(
                    f,
                    "Riccati equation: {what} did not converge in {iterations} iterations"
                )
            }
        }
    }
}

impl std::error::Error for CareError {}

/// An LQR design for u = -G x.
#[derive(Debug, Clone)]
pub struct Lqr {
    /// The stabilizing solution of the Riccati equation.
    pub p: DMatrix<f64>,
    /// G = R^-1 B^T P.
    pub gain: DMatrix<f64>,
    /// Eigenvalues of A - B G, all in the open left half plane.
    pub closed_loop_eigenvalues: Vec<Complex<f64>>,
}

const MAX_SIGN_ITERATIONS: usize = 100;
const MAX_REFINEMENTS: usize = 4;

/// The stabilizing solution P of A^T P + P A - P B R^-1 B^T P + Q = 0.
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, CareError> {
    lqr(a, b, q, r).map(|design| design.p)
}

/// LQR design: P, G = R^-1 B^T P and the closed-loop eigenvalues of A - B G.
pub fn lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<Lqr, CareError> {
    let n = a.nrows();
    check_shape("A", a, (n, n))?;
    if n == 0 {
        return Err(CareError::DimensionMismatch {
            matrix: "A",
            expected: (1, 1),
            found: (0, 0),
        });
    }
    let m = b.ncols();
    check_shape("B", b, (n, m.max(1)))?;
    check_shape("Q", q, (n, n))?;
    check_shape("R", r, (m, m))?;
    for (name, x) in [("A", a), ("B", b), ("Q", q), ("R", r)] {
        if x.iter().any(|v| !v.is_finite()) {
            return Err(CareError::NonFinite { matrix: name });
        }
    }
    let r = symmetrized(r).map_err(|detail| CareError::RNotPositiveDefinite { detail })?;
    let q = symmetrized(q).map_err(|detail| CareError::QNotPositiveSemidefinite { detail })?;
    let r_chol = r
        .clone()
        .cholesky()
        .ok_or_else(|| CareError::RNotPositiveDefinite {
            detail: "its Cholesky factorization failed".into(),
        })?;
    let q_min = min_symmetric_eigenvalue(&q)?;
    if q_min < -1e-12 * q.amax() {
        return Err(CareError::QNotPositiveSemidefinite {
            detail: format!("smallest eigenvalue {q_min:e}"),
        });
    }

    let r_inv_bt = r_chol.solve(&b.transpose());
    let s = sym(&(b * &r_inv_bt));
    let w = hamiltonian_sign(a, &s, &q)?;
    let mut p = stable_graph(&w, n)?;
    refine(a, &s, &q, &mut p);

    let gain = r_chol.solve(&(b.transpose() * &p));
    let closed_loop_eigenvalues = eigenvalues(&(a - b * &gain))?;
    if let Some(worst) = closed_loop_eigenvalues
        .iter()
        .find(|l| l.re.is_nan() || l.re >= 0.0)
    {
        return Err(CareError::NoStabilizingSolution {
            detail: format!("the best solution found leaves the closed-loop eigenvalue {worst}"),
        });
    }
    let p_min = min_symmetric_eigenvalue(&p)?;
    if p_min < -1e-8 * p.amax() {
        return Err(CareError::NoStabilizingSolution {
            detail: format!("the solution found is indefinite (eigenvalue {p_min:e})"),
        });
    }
    Ok(Lqr {
        p,
        gain,
        closed_loop_eigenvalues,
    })
}

/// A^T P + P A - P S P + Q: what the refinement drives to zero and tests measure.
pub fn residual(
    a: &DMatrix<f64>,
    s: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> DMatrix<f64> {
    let pa = p * a;
    sym(&(&pa + pa.transpose() - p * s * p + q))
}

/// The X with A^T X + X A + C = 0, for Hurwitz A and symmetric C. It is half the (1,2) block
/// of sign([[A^T, C], [0, -A]]), so the same Newton iteration as the Riccati solver works on the
/// blocks at O(n^3) per step instead of an n^2 x n^2 Kronecker system.
pub fn lyapunov(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Result<DMatrix<f64>, CareError> {
    let n = a.nrows();
    check_shape("A", a, (n, n))?;
    check_shape("C", c, (n, n))?;
    let mut e = a.transpose();
    let mut x = c.clone();
    let mut scaling = true;
    let mut previous = f64::INFINITY;
    for _ in 0..MAX_SIGN_ITERATIONS {
        let singular = || CareError::NoStabilizingSolution {
            detail: "the Lyapunov operator's A is singular, so not Hurwitz".into(),
        };
        let (e_inv, log_det) = inverse_and_log_det(&e).ok_or_else(singular)?;
        let g = if scaling {
            (-log_det / n as f64).exp()
        } else {
            1.0
        };
        let e_new = (&e * g + &e_inv / g) * 0.5;
        let x_new = sym(&((&x * g + &e_inv * &x * e_inv.transpose() / g) * 0.5));
        let change = norm1(&(&e_new - &e)) / norm1(&e_new);
        e = e_new;
        x = x_new;
        scaling = change > 1e-2;
        if change < 1e-14 || (change < 1e-8 && change >= previous) {
            break;
        }
        previous = change;
    }
    // The iteration drives e to -I exactly when A is Hurwitz.
    let off = (&e + DMatrix::identity(n, n)).amax();
    if off.is_nan() || off >= 1e-8 {
        return Err(CareError::NotConverged {
            what: "Lyapunov sign iteration",
            iterations: MAX_SIGN_ITERATIONS,
        });
    }
    Ok(x * 0.5)
}

fn check_shape(
    name: &'static str,
    x: &DMatrix<f64>,
    expected: (usize, usize),
) -> Result<(), CareError> {
    if x.shape() == expected {
        Ok(())
    } else {
        Err(CareError::DimensionMismatch {
            matrix: name,
            expected,
            found: x.shape(),
        })
    }
}

fn sym(x: &DMatrix<f64>) -> DMatrix<f64> {
    (x + x.transpose()) * 0.5
}

/// The symmetric part, refusing matrices that are not symmetric to rounding.
fn symmetrized(x: &DMatrix<f64>) -> Result<DMatrix<f64>, String> {
    let asym = (x - x.transpose()).amax();
    if asym > 1e-10 * x.amax() {
        return Err(format!("it is not symmetric: max |X - X^T| = {asym:e}"));
    }
    Ok(sym(x))
}

fn min_symmetric_eigenvalue(x: &DMatrix<f64>) -> Result<f64, CareError> {
    let iterations = 1000 * x.nrows().max(1);
    let eig = SymmetricEigen::try_new(x.clone(), f64::EPSILON, iterations).ok_or(
        CareError::NotConverged {
            what: "symmetric eigenvalue check",
            iterations,
        },
    )?;
    Ok(eig
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min))
}

fn eigenvalues(x: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, CareError> {
    eig::eigenvalues(x).ok_or(CareError::NotConverged {
        what: "closed-loop eigenvalue QR iteration",
        iterations: x.nrows(),
    })
}

fn norm1(x: &DMatrix<f64>) -> f64 {
    x.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// X^-1 and log |det X| from one LU factorization; the logarithm keeps the determinant scaling
/// from overflowing. None when X is singular or the result is not finite.
fn inverse_and_log_det(x: &DMatrix<f64>) -> Option<(DMatrix<f64>, f64)> {
    let lu = x.clone().lu();
    let log_det: f64 = lu.u().diagonal().iter().map(|u| u.abs().ln()).sum();
    let inv = lu.try_inverse()?;
    (log_det.is_finite() && inv.iter().all(|v| v.is_finite())).then_some((inv, log_det))
}

/// sign(H) by Newton's iteration Z <- (c Z + (c Z)^-1) / 2 with determinant scaling
/// c = |det Z|^(-1/2n), which removes the slow initial phase when eigenvalues are far from +-1.
fn hamiltonian_sign(
    a: &DMatrix<f64>,
    s: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> Result<DMatrix<f64>, CareError> {
    let n = a.nrows();
    let dim = 2 * n;
    let mut z = DMatrix::zeros(dim, dim);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-s));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let on_axis = || CareError::NoStabilizingSolution {
        detail: "the Hamiltonian has an eigenvalue on the imaginary axis".into(),
    };
    let mut scaling = true;
    let mut previous = f64::INFINITY;
    for _ in 0..MAX_SIGN_ITERATIONS {
        let (z_inv, log_det) = inverse_and_log_det(&z).ok_or_else(on_axis)?;
        let c = if scaling {
            (-log_det / dim as f64).exp()
        } else {
            1.0
        };
        let z_new = (&z * c + z_inv / c) * 0.5;
        if z_new.iter().any(|v| !v.is_finite()) {
            return Err(on_axis());
        }
        let change = norm1(&(&z_new - &z)) / norm1(&z_new);
        z = z_new;
        scaling = change > 1e-2;
        // Quadratic convergence ends at rounding level; a change that stops shrinking means it has.
        if change < 1e-14 || (change < 1e-8 && change >= previous) {
            break;
        }
        previous = change;
    }
    // Eigenvalues on (or numerically at) the axis keep the iteration from ever reaching sign^2 = I.
    let defect = (&z * &z - DMatrix::identity(dim, dim)).amax() / z.amax().max(1.0);
    if defect.is_nan() || defect >= 1e-6 {
        return Err(CareError::NoStabilizingSolution {
            detail: format!(
                "the sign iteration of the Hamiltonian did not settle (|W^2 - I| = {defect:e}): \
                 it has eigenvalues on or next to the imaginary axis"
            ),
        });
    }
    Ok(z)
}

/// P from (W + I) [I; P] = 0, the stable subspace being the kernel of W + I: least squares
/// [[W12], [W22 + I]] P = -[[W11 + I], [W21]]. Rank deficiency means that subspace is not a graph.
fn stable_graph(w: &DMatrix<f64>, n: usize) -> Result<DMatrix<f64>, CareError> {
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::zeros(2 * n, n);
    let mut rhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(w.view((n, n), (n, n)) + &eye));
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(w.view((0, 0), (n, n)) + &eye)));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-w.view((n, 0), (n, n))));
    let iterations = 1000 * n;
    let svd = nalgebra::SVD::try_new(lhs, true, true, f64::EPSILON, iterations).ok_or(
        CareError::NotConverged {
            what: "least-squares SVD",
            iterations,
        },
    )?;
    let sigma = &svd.singular_values;
    let (s_max, s_min) = (sigma.max(), sigma.min());
    if s_min.is_nan() || s_min <= 1e-12 * s_max {
        return Err(CareError::NoStabilizingSolution {
            detail: format!(
                "the stable invariant subspace of the Hamiltonian is not a graph over the state \
                 (singular values {s_min:e} / {s_max:e})"
            ),
        });
    }
    let p = svd.solve(&rhs, 0.0).map_err(|_| CareError::NotConverged {
        what: "least-squares SVD",
        iterations,
    })?;
    Ok(sym(&p))
}

/// Newton-Kleinman in correction form: (A - S P)^T X + X (A - S P) = -Res(P), P += X. Steps
/// that do not lower the residual are refused, so this can only improve the sign-function P.
fn refine(a: &DMatrix<f64>, s: &DMatrix<f64>, q: &DMatrix<f64>, p: &mut DMatrix<f64>) {
    let mut res = residual(a, s, q, p);
    let mut res_norm = res.amax();
    for _ in 0..MAX_REFINEMENTS {
        if res_norm <= 4.0 * f64::EPSILON * q.amax().max(p.amax()) {
            return;
        }
        let closed = a - s * &*p;
        let Ok(x) = lyapunov(&closed, &res) else {
            return;
        };
        let candidate = sym(&(&*p + x));
        let cand_res = residual(a, s, q, &candidate);
        let cand_norm = cand_res.amax();
        if cand_norm.is_nan() || cand_norm >= res_norm {
            return;
        }
        *p = candidate;
        res = cand_res;
        res_norm = cand_norm;
    }
}

#[cfg(test)]
mod tests;
