//! The arm with its hub clamped (`hub_clamped`): theta held at theta_start and theta_dot at 0, so
//! the beam vibrates on a clamped root. Row j of M(delta) q'' = r with theta'' = theta' = 0 is
//!
//!   Mee delta'' = -K delta - C delta' - g cos(theta_s) G + g sin(theta_s) Gg delta,
//!
//! (the last term with geometric stiffening only; M(delta) differs from M0 in its theta-theta
//! entry alone, so Mee is constant), and the hub row gives the torque the clamp applies,
//!
//!   tau_c = M0_theta,e delta'' - r_0,   r_0 = T - g (mg0 cos theta_s - sin theta_s G^T delta)
//!                                              + 1/2 g cos theta_s delta^T Gg delta,
//!
//! g1 (proportional to theta') vanishing. Both are affine in the state, so the Jacobian is exact
//! and constant: delta'' = A delta + B delta' + c.

use crate::arm::{ArmMatrices, ArmParams, ModelVariant, PhysicsOptions};

#[derive(Debug, Clone)]
pub(crate) struct ClampedHub {
    n: usize,
    /// A = Mee^-1 (-K + g sin theta_s Gg), B = -Mee^-1 C, row-major n x n; c = -g cos theta_s Mee^-1 G.
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    /// M0's hub row over the modes, M0_theta,e.
    coupling: Vec<f64>,
    /// The reaction's own terms: g mg0 cos theta_s, the load g sin theta_s G, and
    /// g cos theta_s (Gg + Gg^T) / 2 (zero without stiffening).
    weight_moment: f64,
    load: Vec<f64>,
    curvature: Vec<f64>,
}

impl ClampedHub {
    /// The equations of the arm `params` (mode eigenvalues as shaped) clamped at `theta`.
    pub fn new(
        params: &ArmParams,
        variant: ModelVariant,
        options: &PhysicsOptions,
        theta: f64,
    ) -> Result<Self, String> {
        let mats = ArmMatrices::new(params);
        let n = mats.n;
        let diagonal = variant == ModelVariant::Paper;
        let mee_inv = mats
            .mass_ee()
            .cholesky()
            .map(|c| c.inverse())
            .ok_or("the elastic block of the mass matrix is not positive definite")?;
        let g = options.g;
        let (sn, cs) = theta.sin_cos();
        let stiff = options.geometric_stiffening && g != 0.0;
        let mut force = -mats.stiffness_used(diagonal);
        if stiff {
            force += &mats.gravity_geometric * (g * sn);
        }
        let damping = if options.damped() {
            -mats.modal_damping(&options.zeta, diagonal)
        } else {
            nalgebra::DMatrix::zeros(n, n)
        };
        let weight = nalgebra::DVector::from_column_slice(&mats.gravity_delta) * (-g * cs);
        let row_major = |m: &nalgebra::DMatrix<f64>| m.transpose().as_slice().to_vec();
        let curvature = if stiff {
            (&mats.gravity_geometric + mats.gravity_geometric.transpose()) * (0.5 * g * cs)
        } else {
            nalgebra::DMatrix::zeros(n, n)
        };
        Ok(ClampedHub {
            n,
            a: row_major(&(&mee_inv * force)),
            b: row_major(&(&mee_inv * damping)),
            c: (&mee_inv * weight).as_slice().to_vec(),
            coupling: (1..=n).map(|j| mats.mass[(0, j)]).collect(),
            weight_moment: g * mats.gravity_theta * cs,
            load: mats.gravity_delta.iter().map(|v| g * sn * v).collect(),
            curvature: row_major(&curvature),
        })
    }

    /// delta'' at the modal state (delta, delta'), into `out`; with `affine` false the constant
    /// c is left out (the directional derivative along (delta, delta')).
    fn accelerations(&self, delta: &[f64], rate: &[f64], affine: bool, out: &mut [f64]) {
        let n = self.n;
        for (i, o) in out.iter_mut().enumerate().take(n) {
            let (a, b) = (&self.a[i * n..(i + 1) * n], &self.b[i * n..(i + 1) * n]);
            let mut acc = if affine { self.c[i] } else { 0.0 };
            for j in 0..n {
                acc += a[j] * delta[j] + b[j] * rate[j];
            }
            *o = acc;
        }
    }

    /// dx = f(x) with x = (theta, delta, theta_dot, delta_dot): the hub rows are zero.
    pub fn derivatives(&self, x: &[f64], dx: &mut [f64]) {
        let n = self.n;
        dx[0] = 0.0;
        dx[n + 1] = 0.0;
        dx[1..=n].copy_from_slice(&x[n + 2..]);
        let (delta, rate) = (&x[1..=n], &x[n + 2..]);
        self.accelerations(delta, rate, true, &mut dx[n + 2..]);
    }

    /// The directional derivative of `derivatives` along `seed` (the torque does not enter).
    pub fn derivatives_directional(&self, seed: &[f64], out: &mut [f64]) {
        let n = self.n;
        out[0] = 0.0;
        out[n + 1] = 0.0;
        out[1..=n].copy_from_slice(&seed[n + 2..]);
        let (delta, rate) = (&seed[1..=n], &seed[n + 2..]);
        self.accelerations(delta, rate, false, &mut out[n + 2..]);
    }

    /// The clamp's torque at the state `x` under the input torque `torque`; `dx` is
    /// `derivatives(x)`.
    pub fn reaction(&self, x: &[f64], dx: &[f64], torque: f64) -> f64 {
        let n = self.n;
        let delta = &x[1..=n];
        let inertial: f64 = self
            .coupling
            .iter()
            .zip(&dx[n + 2..])
            .map(|(m, a)| m * a)
            .sum();
        let load: f64 = self.load.iter().zip(delta).map(|(l, d)| l * d).sum();
        inertial - torque + self.weight_moment - load - 0.5 * self.quadratic(delta, delta)
    }

    /// The reaction's directional derivative along (seed of x, seed of the torque); `d_dx` is
    /// `derivatives_directional(seed)`.
    pub fn reaction_directional(&self, x: &[f64], seed: &[f64], d_dx: &[f64], dtorque: f64) -> f64 {
        let n = self.n;
        let (delta, d_delta) = (&x[1..=n], &seed[1..=n]);
        let inertial: f64 = self
            .coupling
            .iter()
            .zip(&d_dx[n + 2..])
            .map(|(m, a)| m * a)
            .sum();
        let load: f64 = self.load.iter().zip(d_delta).map(|(l, d)| l * d).sum();
        inertial - dtorque - load - self.quadratic(delta, d_delta)
    }

    /// u^T S v for the symmetric curvature S.
    fn quadratic(&self, u: &[f64], v: &[f64]) -> f64 {
        let n = self.n;
        (0..n)
            .map(|i| {
                u[i] * (0..n)
                    .map(|j| self.curvature[i * n + j] * v[j])
                    .sum::<f64>()
            })
            .sum()
    }
}
