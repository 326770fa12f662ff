//! The terms the physics options (`arm::PhysicsOptions`) add to the controller's model of the
//! plant (`PlantTerms`), with the design's K (diagonal for the paper's equations, coupled for the
//! full model's):
//!
//!   the weight's load on the hub, r_0 = T - grav0(theta, delta), with
//!     grav0 = g (mg0 cos theta - sin theta G^T delta) [- 1/2 g cos theta delta^T Gg delta],
//!   the modal weight, r_e gains -g cos theta G, and with geometric stiffening the rotating and
//!   weighted beam's stiffness K_eff = K_d - theta_dot^2 (Mw - Kg) - g sin theta Gg
//!   (bracketed terms and K_eff with geometric stiffening only).
//!
//! grav0 is evaluated at the measured deflection: the slow law then cancels the hub's whole
//! gravity torque, and r_0 = T_bar - grav0 = M11 v is exactly the torque that accelerates the arm,
//! so the quasi-steady balance H22^-1 H21 r_0 + r_e(delta_bar) = 0 is linear in delta_bar:
//! K_eff delta_bar = H22^-1 H21 r_0 - g cos theta G. At a static balance of the plant (delta
//! measured = delta_bar) this is the plant's own equation, every gravity term included.
//!
//! Everything here runs on the FMU's hot path: stack arrays of `MAX_MODES`, no allocation.

use crate::arm::dynamics::MAX_MODES;
use crate::arm::{ArmMatrices, PhysicsOptions};
use std::fmt;

/// The option terms of the plant model, row-major n x n matrices.
#[derive(Debug, Clone, Default)]
pub struct PlantTerms {
    pub n: usize,
    /// Gravity [m/s2]; 0 switches every gravity term off.
    pub g: f64,
    /// mg0 = m L/2 + M_p L and G_j (`ArmMatrices::gravity_theta`, `gravity_delta`).
    pub gravity_theta: f64,
    pub gravity_delta: Vec<f64>,
    /// With geometric stiffening: Mw - Kg and Gg; without, both empty.
    pub stiffening: bool,
    pub centrifugal: Vec<f64>,
    pub gravity_geometric: Vec<f64>,
    /// The hub rate at which K_d - theta_dot^2 (Mw - Kg) turns singular (infinite if never, or
    /// without stiffening), for `QuasiSteadyError`: computed here so the error path does not
    /// allocate either.
    pub critical_rate: f64,
}

/// The quasi-steady deflection (15) does not exist at this state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum QuasiSteadyError {
    /// K_eff = K_d - theta_dot^2 (Mw - Kg) - g sin theta Gg is not positive definite: the hub
    /// turns faster than the stiffened beam can hold a quasi-steady deflection
    /// (`critical_rate` is that limit at g = 0; infinite when Mw - Kg has no positive direction).
    BeamSoftened {
        theta: f64,
        theta_dot: f64,
        critical_rate: f64,
    },
}

impl fmt::Display for QuasiSteadyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            QuasiSteadyError::BeamSoftened {
                theta,
                theta_dot,
                critical_rate,
            } => {
                write!(
                    f,
                    "composite law with geometric stiffening: at theta = {theta} rad, theta_dot = \
                 {theta_dot} rad/s the rotating beam's stiffness K - theta_dot^2 (Mw - Kg) - g sin \
                 theta Gg is not positive definite, so there is no quasi-steady deflection (15)"
                )?;
                if critical_rate.is_finite() {
                    write!(
                        f,
                        " (without gravity |theta_dot| must stay below {critical_rate} rad/s)"
                    )?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for QuasiSteadyError {}

impl PlantTerms {
    /// The terms for the paper's diagonal K.
    pub fn new(mats: &ArmMatrices, options: &PhysicsOptions) -> Self {
        Self::with_stiffness(mats, options, &mats.stiffness_used(true))
    }

    /// The terms for the design's stiffness K (diagonal or coupled).
    pub fn with_stiffness(
        mats: &ArmMatrices,
        options: &PhysicsOptions,
        stiffness: &nalgebra::DMatrix<f64>,
    ) -> Self {
        let n = mats.n;
        let row_major = |m: &nalgebra::DMatrix<f64>| m.transpose().as_slice().to_vec();
        let stiffening = options.geometric_stiffening;
        let centrifugal = &mats.mw - &mats.geometric;
        PlantTerms {
            n,
            g: options.g,
            gravity_theta: mats.gravity_theta,
            gravity_delta: mats.gravity_delta.clone(),
            stiffening,
            critical_rate: if stiffening {
                critical_rate(stiffness, &centrifugal)
            } else {
                f64::INFINITY
            },
            centrifugal: if stiffening {
                row_major(&centrifugal)
            } else {
                Vec::new()
            },
            gravity_geometric: if stiffening {
                row_major(&mats.gravity_geometric)
            } else {
                Vec::new()
            },
        }
    }

    /// Whether the laws are the paper's (no gravity, no stiffening): then they run the paper's
    /// code path, with no option term, bit for bit. Damping only changes the gains.
    pub fn is_paper(&self) -> bool {
        self.g == 0.0 && !self.stiffening
    }

    /// x^T A y for one of this model's row-major n x n matrices.
    pub fn form(&self, a: &[f64], x: &[f64], y: &[f64]) -> f64 {
        let n = self.n;
        (0..n).map(|j| x[j] * dot(&a[j * n..(j + 1) * n], y)).sum()
    }

    /// grav0(theta, delta), the gravity torque on the hub (see the module comment).
    pub fn gravity_torque(&self, theta: f64, delta: &[f64]) -> f64 {
        if self.g == 0.0 {
            return 0.0;
        }
        let (sn, cs) = theta.sin_cos();
        let mut t = self.g * (self.gravity_theta * cs - sn * dot(&self.gravity_delta, delta));
        if self.stiffening {
            t -= 0.5 * self.g * cs * self.form(&self.gravity_geometric, delta, delta);
        }
        t
    }

    /// d grav0 / d theta, and d grav0 / d delta into `out` (n entries).
    pub fn gravity_torque_gradient(&self, theta: f64, delta: &[f64], out: &mut [f64]) -> f64 {
        let n = self.n;
        if self.g == 0.0 {
            out[..n].fill(0.0);
            return 0.0;
        }
        let (sn, cs) = theta.sin_cos();
        let g = self.g;
        let mut d_theta = -g * (self.gravity_theta * sn + cs * dot(&self.gravity_delta, delta));
        for (o, gd) in out[..n].iter_mut().zip(&self.gravity_delta) {
            *o = -g * sn * gd;
        }
        if self.stiffening {
            let gg = &self.gravity_geometric;
            d_theta += 0.5 * g * sn * self.form(gg, delta, delta);
            for (j, o) in out[..n].iter_mut().enumerate() {
                *o -= g * cs * dot(&gg[j * n..(j + 1) * n], delta);
            }
        }
        d_theta
    }

    /// Cholesky factor (lower, row-major, in `l`) of K_eff at (theta, theta_dot) for the
    /// stiffness K (row-major n x n: diagonal for the paper's equations, coupled for the full
    /// model's); only a model with geometric stiffening has K_eff (panics otherwise).
    pub fn factor_k_eff(
        &self,
        stiffness: &[f64],
        theta: f64,
        theta_dot: f64,
        l: &mut [f64; MAX_MODES * MAX_MODES],
    ) -> Result<(), QuasiSteadyError> {
        assert!(self.stiffening, "K_eff is the stiffened beam's");
        let n = self.n;
        let w2 = theta_dot * theta_dot;
        let g_sin = self.g * theta.sin();
        for i in 0..n {
            for j in 0..n {
                let ij = i * n + j;
                l[ij] =
                    stiffness[ij] - w2 * self.centrifugal[ij] - g_sin * self.gravity_geometric[ij];
            }
        }
        if cholesky_in_place(n, l) {
            Ok(())
        } else {
            Err(QuasiSteadyError::BeamSoftened {
                theta,
                theta_dot,
                critical_rate: self.critical_rate,
            })
        }
    }
}

/// The smallest |theta_dot| at which K - theta_dot^2 C is singular: theta_dot^2 =
/// 1 / lambda_max(L^-1 C L^-T), K = L L^T (infinite for a K that does not factorize: the
/// design refuses such a K first).
fn critical_rate(stiffness: &nalgebra::DMatrix<f64>, c: &nalgebra::DMatrix<f64>) -> f64 {
    let Some(l_inv) = stiffness
        .clone()
        .cholesky()
        .and_then(|f| f.l().try_inverse())
    else {
        return f64::INFINITY;
    };
    let s = &l_inv * c * l_inv.transpose();
    let s = (&s + s.transpose()) * 0.5;
    let lambda = s.symmetric_eigenvalues().max();
    if lambda > 0.0 {
        (1.0 / lambda).sqrt()
    } else {
        f64::INFINITY
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// In-place Cholesky A = L L^T of the leading n x n block (row-major, lower triangle written);
/// false unless A is positive definite (a NaN entry counts as not).
fn cholesky_in_place(n: usize, a: &mut [f64; MAX_MODES * MAX_MODES]) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    true
}

/// Solves L L^T x = b in place with the factor of `cholesky_in_place`.
pub fn cholesky_solve(n: usize, l: &[f64; MAX_MODES * MAX_MODES], b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    /// K_d - w^2 C with C = I is singular first at w^2 = min k_i.
    #[test]
    fn critical_rate_is_where_the_spun_stiffness_turns_singular() {
        let c = DMatrix::identity(2, 2);
        let k = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![9.0, 4.0]));
        assert!((critical_rate(&k, &c) - 2.0).abs() < 1e-15);
        assert_eq!(critical_rate(&k, &(-c)), f64::INFINITY);
    }

    #[test]
    fn stack_cholesky_solves_like_nalgebra() {
        let n = 4;
        let a = DMatrix::from_fn(n, n, |i, j| 1.0 / (1.0 + i as f64 + j as f64))
            + DMatrix::identity(n, n);
        let b = DVector::from_fn(n, |i, _| (i as f64).sin() + 0.3);
        let mut l = [0.0; MAX_MODES * MAX_MODES];
        l[..n * n].copy_from_slice(a.transpose().as_slice());
        assert!(cholesky_in_place(n, &mut l));
        let mut x = b.as_slice().to_vec();
        cholesky_solve(n, &l, &mut x);
        let want = a.clone().cholesky().unwrap().solve(&b);
        for (x, w) in x.iter().zip(want.iter()) {
            assert!((x - w).abs() < 1e-14, "{x} vs {w}");
        }
        l[..n * n].copy_from_slice((-a).transpose().as_slice());
        assert!(!cholesky_in_place(n, &mut l));
    }
}
