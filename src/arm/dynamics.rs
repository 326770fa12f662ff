//! The equations of motion (1) as a first-order system, allocation-free.
//!
//! State y = (theta, delta_1..n, theta', delta_1'..n'), q = (theta, delta). With
//! M(delta) = M0 + s e0 e0^T, s = delta^T Mw delta (zero for the paper's equations),
//!
//!   M(delta) q'' = r,   r_0 = T - g1,   r_j = theta'^2 (Mw delta)_j - (K delta)_j,
//!   g1 = 2 theta' delta^T Mw delta'   (full model only; the paper sets g1 = 0).
//!
//! With `PhysicsOptions` (all off by default, when the equations above hold bit for bit):
//!
//!   geometric stiffening: Mw is replaced by Mw - Kg everywhere it appears (r_j, s and g1), the
//!                         foreshortening term of the kinetic energy (see `matrices`);
//!   modal damping:        r_j -= (C delta')_j, C of `ArmMatrices::modal_damping`;
//!   gravity:              r -= dV_g/dq, V_g = g (mg0 sin theta + cos theta G^T delta):
//!                         r_0 -= g (mg0 cos theta - sin theta G^T delta), r_j -= g cos theta G_j;
//!                         with stiffening also V_g -= 1/2 g sin theta delta^T Gg delta:
//!                         r_0 += 1/2 g cos theta delta^T Gg delta, r_j += g sin theta (Gg delta)_j.
//!
//! M(delta)^-1 is a rank-one (Sherman-Morrison) update of the constant M0^-1, so one evaluation
//! costs O(n^2) and never factorizes.

use super::matrices::ArmMatrices;
use super::params::{ArmParams, ModelVariant, ParamError, PhysicsOptions};
use crate::integrator::OdeSystem;

/// Everything the right-hand side needs, precomputed once per parameter set.
#[derive(Debug, Clone)]
pub struct ArmDynamics {
    pub variant: ModelVariant,
    pub n: usize,
    /// M0^-1, row-major, (n+1)^2.
    pub(crate) m0_inv: Vec<f64>,
    /// The centrifugal matrix, row-major, n^2: Mw, or Mw - Kg with geometric stiffening (the
    /// foreshortening term enters wherever Mw does, with the opposite sign).
    pub(crate) mw: Vec<f64>,
    /// Whether any damping ratio is nonzero; `damping` is C, row-major, n^2 (zeros otherwise).
    pub(crate) damped: bool,
    /// Damping or gravity on: `rhs` runs its copy with their forces.
    pub(crate) option_forces: bool,
    pub(crate) damping: Vec<f64>,
    /// Gravity g and its loads per unit g: mg0 = m L/2 + M_p L, G_j = m int phi_j + M_p phi_j(1).
    pub(crate) g: f64,
    pub(crate) gravity_theta: f64,
    pub(crate) gravity_delta: Vec<f64>,
    /// With stiffening and gravity both on: Gg, row-major, n^2 (`gravity_stiffening` says which).
    pub(crate) gravity_stiffening: bool,
    pub(crate) gravity_geometric: Vec<f64>,
    /// K as integrated (full) or its diagonal (paper), row-major, n^2.
    pub(crate) k: Vec<f64>,
    /// M0 and phi_j(1), for energies and outputs.
    pub m0: Vec<f64>,
    pub phi_tip: Vec<f64>,
    /// Beam length, for the tip position.
    pub l: f64,
    /// Hub torque T, held constant by the integrator over a communication step.
    pub torque: f64,
    /// (theta's bits, sin theta, cos theta) of the last `tip_position`.
    last_sin_cos: std::cell::Cell<(u64, f64, f64)>,
}

impl ArmDynamics {
    /// The paper's or the full equations, without the options beyond them.
    pub fn new(params: &ArmParams, variant: ModelVariant) -> Result<Self, ParamError> {
        Self::with_options(params, variant, &PhysicsOptions::default())
    }

    /// The equations with geometric stiffening, modal damping and gravity as `options` say.
    pub fn with_options(
        params: &ArmParams,
        variant: ModelVariant,
        options: &PhysicsOptions,
    ) -> Result<Self, ParamError> {
        params.validate()?;
        options.validate(params.modes())?;
        if params.modes() > MAX_MODES {
            return Err(ParamError(format!(
                "{} modes exceed the supported {MAX_MODES}",
                params.modes()
            )));
        }
        let mats = ArmMatrices::new(params);
        let n = mats.n;
        let m0_inv = mats
            .mass
            .clone()
            .cholesky()
            .map(|c| c.inverse())
            .ok_or_else(|| {
                ParamError("the mass matrix is not positive definite for these parameters".into())
            })?;
        let diagonal = variant == ModelVariant::Paper;
        let k = mats.stiffness_used(diagonal);
        let row_major = |m: &nalgebra::DMatrix<f64>| m.transpose().as_slice().to_vec();
        // Without the option Mw is taken as is (not Mw - 0), so the default equations keep their bits.
        let centrifugal = if options.geometric_stiffening {
            &mats.mw - &mats.geometric
        } else {
            mats.mw.clone()
        };
        let damped = options.damped();
        let damping = if damped {
            mats.modal_damping(&options.zeta, diagonal)
        } else {
            nalgebra::DMatrix::zeros(n, n)
        };
        Ok(ArmDynamics {
            variant,
            n,
            m0_inv: row_major(&m0_inv),
            mw: row_major(&centrifugal),
            damped,
            option_forces: damped || options.g != 0.0,
            damping: row_major(&damping),
            g: options.g,
            gravity_theta: mats.gravity_theta,
            gravity_delta: mats.gravity_delta.clone(),
            gravity_stiffening: options.geometric_stiffening && options.g != 0.0,
            gravity_geometric: row_major(&mats.gravity_geometric),
            k: row_major(&k),
            m0: row_major(&mats.mass),
            phi_tip: mats.phi_tip.clone(),
            l: params.l,
            torque: 0.0,
            last_sin_cos: std::cell::Cell::new((0.0f64.to_bits(), 0.0, 1.0)),
        })
    }

    pub fn state_len(&self) -> usize {
        2 * (self.n + 1)
    }

    /// delta^T A x for an n x n row-major A.
    fn quad(&self, a: &[f64], delta: &[f64], x: &[f64]) -> f64 {
        let n = self.n;
        let mut acc = 0.0;
        for j in 0..n {
            let row = &a[j * n..(j + 1) * n];
            acc += delta[j] * row.iter().zip(x).map(|(r, v)| r * v).sum::<f64>();
        }
        acc
    }

    /// The rotary-inertia increment s = delta^T Mw delta of the full model.
    fn rotary_increment(&self, delta: &[f64]) -> f64 {
        match self.variant {
            ModelVariant::Paper => 0.0,
            ModelVariant::Full => self.quad(&self.mw, delta, delta),
        }
    }

    /// Kinetic plus elastic plus gravitational energy of the equations integrated (the full
    /// model's first integral without torque and damping).
    pub fn energy(&self, y: &[f64]) -> f64 {
        self.energy_and_gravity(y).0
    }

    /// (`energy`, `gravity_potential`) at `y`, the potential evaluated once.
    pub fn energy_and_gravity(&self, y: &[f64]) -> (f64, f64) {
        let gravity = self.gravity_potential(y);
        (self.energy_without_gravity(y) + gravity, gravity)
    }

    /// `energy_and_gravity` with `n` = `self.n` given: a constant in a caller's copy for the
    /// two-mode arm (the validity record reads it every step), the same operations.
    #[inline(always)]
    pub(crate) fn energy_and_gravity_n(&self, n: usize, y: &[f64]) -> (f64, f64) {
        let gravity = self.gravity_potential(y);
        (self.energy_without_gravity_n(n, y) + gravity, gravity)
    }

    /// V_g = g (mg0 sin theta + cos theta G^T delta), with geometric stiffening also
    /// - 1/2 g sin theta delta^T Gg delta; zero in a horizontal plane.
    #[inline]
    pub fn gravity_potential(&self, y: &[f64]) -> f64 {
        // Inline, the loaded case out of line: the validity record asks every step.
        if self.g == 0.0 {
            return 0.0;
        }
        self.gravity_potential_loaded(y)
    }

    /// `gravity_potential` with gravity on.
    #[inline(never)]
    fn gravity_potential_loaded(&self, y: &[f64]) -> f64 {
        let load: f64 = self
            .gravity_delta
            .iter()
            .zip(&y[1..=self.n])
            .map(|(a, b)| a * b)
            .sum();
        let (sn, cs) = y[0].sin_cos();
        let mut v = self.g * (self.gravity_theta * sn + cs * load);
        if self.gravity_stiffening {
            let delta = &y[1..=self.n];
            v -= 0.5 * self.g * sn * self.quad(&self.gravity_geometric, delta, delta);
        }
        v
    }

    /// The power the modal damping takes out, delta'^T C delta' (>= 0).
    pub fn dissipated_power(&self, y: &[f64]) -> f64 {
        if !self.damped {
            return 0.0;
        }
        let d = self.n + 1;
        let rate = &y[d + 1..2 * d];
        self.quad(&self.damping, rate, rate)
    }

    /// Transverse velocity of the tip: the base-frame (inertial) velocity of the tip point
    /// projected on the rotating direction e_t = (-sin theta, cos theta) normal to the undeformed
    /// beam axis. The tip is at L e_r + w e_t, so its velocity is (L theta' + w') e_t - w theta' e_r
    /// and the transverse component is L theta' + w'(L), w'(L) = phi_tip . delta'.
    pub fn tip_velocity(&self, y: &[f64]) -> f64 {
        let d = self.n + 1;
        let rate: f64 = self
            .phi_tip
            .iter()
            .zip(&y[d + 1..2 * d])
            .map(|(p, v)| p * v)
            .sum();
        self.l * y[d] + rate
    }

    /// Transverse acceleration of the tip, same direction as `tip_velocity`: the e_t component of
    /// the base-frame acceleration, L theta'' + w''(L) - theta'^2 w(L) (what an accelerometer at
    /// the tip with its axis along e_t reads, gravity aside and the tip slope w_x(L) neglected, as
    /// the model neglects it in the kinematics). `dy` is `rhs(y)`: it carries the torque.
    pub fn tip_acceleration(&self, y: &[f64], dy: &[f64]) -> f64 {
        let d = self.n + 1;
        let acc: f64 = self
            .phi_tip
            .iter()
            .zip(&dy[d + 1..2 * d])
            .map(|(p, v)| p * v)
            .sum();
        self.l * dy[d] + acc - y[d] * y[d] * self.tip_deflection(y)
    }

    /// `tip_acceleration` at the current torque, evaluating `rhs` on the stack (no allocation).
    pub fn tip_acceleration_now(&self, y: &[f64]) -> f64 {
        let mut dy = [0.0f64; 2 * (MAX_MODES + 1)];
        let m = self.state_len();
        self.rhs(&y[..m], &mut dy[..m]);
        self.tip_acceleration(y, &dy[..m])
    }

    fn energy_without_gravity(&self, y: &[f64]) -> f64 {
        self.energy_without_gravity_n(self.n, y)
    }

    #[inline(always)]
    fn energy_without_gravity_n(&self, n: usize, y: &[f64]) -> f64 {
        let d = n + 1;
        let (q, qd) = y[..2 * d].split_at(d);
        let delta = &q[1..];
        let m0 = &self.m0[..d * d];
        let mut kinetic = 0.0;
        for i in 0..d {
            for j in 0..d {
                kinetic += qd[i] * m0[i * d + j] * qd[j];
            }
        }
        let rotary = match self.variant {
            ModelVariant::Paper => 0.0,
            ModelVariant::Full => Self::quad_n(n, &self.mw[..n * n], delta, delta),
        };
        kinetic += rotary * qd[0] * qd[0];
        0.5 * kinetic + 0.5 * Self::quad_n(n, &self.k[..n * n], delta, delta)
    }

    /// Angular momentum about the hub: dL/dt = T - dV_g/dtheta in both variants (damping is
    /// internal and leaves it alone).
    pub fn angular_momentum(&self, y: &[f64]) -> f64 {
        let d = self.n + 1;
        let (q, qd) = y.split_at(d);
        let row0: f64 = (0..d).map(|j| self.m0[j] * qd[j]).sum();
        row0 + self.rotary_increment(&q[1..]) * qd[0]
    }

    /// Power the paper's truncated equations inject with zero torque: dE/dt = theta'^2 delta'^T Mw delta
    /// (Mw - Kg with geometric stiffening; damping's loss is `dissipated_power`, apart). Zero for
    /// the full model, whose g1 cancels it.
    pub fn spurious_power(&self, y: &[f64]) -> f64 {
        match (self.variant, self.n) {
            (ModelVariant::Full, _) => 0.0,
            (ModelVariant::Paper, n) => self.spurious_power_n(n, y),
        }
    }

    /// `spurious_power` of the paper's equations, `n` = `self.n` given.
    #[inline(always)]
    pub(crate) fn spurious_power_n(&self, n: usize, y: &[f64]) -> f64 {
        let d = n + 1;
        let mw = &self.mw[..n * n];
        y[d] * y[d] * Self::quad_n(n, mw, &y[d + 1..2 * d], &y[1..d])
    }

    /// Tip deflection w(L) = sum_j phi_j(1) delta_j.
    pub fn tip_deflection(&self, y: &[f64]) -> f64 {
        self.tip_deflection_n(self.n, y)
    }

    /// `tip_deflection`, `n` = `self.n` given.
    #[inline(always)]
    pub(crate) fn tip_deflection_n(&self, n: usize, y: &[f64]) -> f64 {
        self.phi_tip[..n]
            .iter()
            .zip(&y[1..=n])
            .map(|(p, d)| p * d)
            .sum()
    }

    /// Tip position (x, y) in the base frame: rotation theta of the point (L, w(L)).
    pub fn tip_position(&self, y: &[f64]) -> (f64, f64) {
        let w = self.tip_deflection(y);
        let (s, c) = self.sin_cos(y[0]);
        (self.l * c - w * s, self.l * s + w * c)
    }

    /// sin and cos of theta, the last pair kept: an importer reads tip_x and tip_y of one state
    /// one after the other, and the pair is most of their cost.
    fn sin_cos(&self, theta: f64) -> (f64, f64) {
        let (bits, s, c) = self.last_sin_cos.get();
        if bits == theta.to_bits() {
            return (s, c);
        }
        let (s, c) = theta.sin_cos();
        self.last_sin_cos.set((theta.to_bits(), s, c));
        (s, c)
    }
}

impl OdeSystem for ArmDynamics {
    fn dim(&self) -> usize {
        self.state_len()
    }

    fn rhs(&self, y: &[f64], dy: &mut [f64]) {
        // The FMU's two modes get their own copy with the sizes known at compile time: the same
        // operations in the same order (so the same bits), unrolled and without bounds checks.
        // The options' forces (damping, gravity) get copies of their own, so the default
        // equations run exactly the paper's operations, with no option code in between.
        match (self.n, self.option_forces) {
            (2, false) => self.rhs_n::<false>(2, y, dy),
            (n, false) => self.rhs_n::<false>(n, y, dy),
            (2, true) => self.rhs_n::<true>(2, y, dy),
            (n, true) => self.rhs_n::<true>(n, y, dy),
        }
    }
}

impl ArmDynamics {
    /// delta^T A x for an n x n row-major A, n given (a constant in `rhs_n`'s fast copy).
    #[inline(always)]
    fn quad_n(n: usize, a: &[f64], delta: &[f64], x: &[f64]) -> f64 {
        let mut acc = 0.0;
        for j in 0..n {
            let row = &a[j * n..(j + 1) * n];
            acc += delta[j] * row.iter().zip(&x[..n]).map(|(r, v)| r * v).sum::<f64>();
        }
        acc
    }

    #[inline(always)]
    fn rhs_n<const OPTIONS: bool>(&self, n: usize, y: &[f64], dy: &mut [f64]) {
        let d = n + 1;
        let y = &y[..2 * d];
        let dy = &mut dy[..2 * d];
        let (q, qd) = y.split_at(d);
        let delta = &q[1..];
        let theta_dot = qd[0];

        // Everything read from the matrices is read before dy is written: the compiler cannot
        // tell that dy and the matrices never overlap, and would load them again after a store.
        let mw = &self.mw[..n * n];
        let k = &self.k[..n * n];
        let m0_inv = &self.m0_inv[..d * d];
        let full = self.variant == ModelVariant::Full;
        let g1 = if full {
            2.0 * theta_dot * Self::quad_n(n, mw, delta, &qd[1..])
        } else {
            0.0
        };
        let s = if full {
            Self::quad_n(n, mw, delta, delta)
        } else {
            0.0
        };
        // (M0 + s e0 e0^T)^-1 = M0^-1 - w c e0^T M0^-1 with c = M0^-1 e0 and w = s / (1 + s c_0)
        // (Sherman-Morrison). w comes from delta alone, so its division runs beside the products
        // of r below, and r then meets one matrix-vector product, as in the paper's equations,
        // instead of a correction after it on the path from one stage to the next.
        let w = if full { s / (1.0 + s * m0_inv[0]) } else { 0.0 };
        let mut scratch = [0.0f64; MAX_MODES + 1];
        let r = &mut scratch[..d];
        r[0] = self.torque - g1;
        let w2 = theta_dot * theta_dot;
        for j in 0..n {
            let mw_row = &mw[j * n..(j + 1) * n];
            let k_row = &k[j * n..(j + 1) * n];
            let mut acc_j = 0.0;
            for (kk, &dk) in delta.iter().enumerate() {
                acc_j += (w2 * mw_row[kk] - k_row[kk]) * dk;
            }
            r[j + 1] = acc_j;
        }
        // The options, compiled out of the default copies (OPTIONS = false).
        if OPTIONS && self.damped {
            let c = &self.damping[..n * n];
            let rate = &qd[1..];
            for j in 0..n {
                let row = &c[j * n..(j + 1) * n];
                r[j + 1] -= row.iter().zip(rate).map(|(a, b)| a * b).sum::<f64>();
            }
        }
        if OPTIONS && self.g != 0.0 {
            let gd = &self.gravity_delta[..n];
            let load: f64 = gd.iter().zip(delta).map(|(a, b)| a * b).sum();
            let (sn, cs) = q[0].sin_cos();
            r[0] -= self.g * (self.gravity_theta * cs - sn * load);
            for j in 0..n {
                r[j + 1] -= self.g * cs * gd[j];
            }
            if self.gravity_stiffening {
                let gg = &self.gravity_geometric[..n * n];
                let mut s2 = 0.0;
                for j in 0..n {
                    let row = &gg[j * n..(j + 1) * n];
                    let gg_delta: f64 = row.iter().zip(delta).map(|(a, b)| a * b).sum();
                    s2 += delta[j] * gg_delta;
                    r[j + 1] += self.g * sn * gg_delta;
                }
                r[0] += 0.5 * self.g * cs * s2;
            }
        }
        // M(delta)^-1 r, solved on the stack, then written once.
        let mut u = [0.0f64; MAX_MODES + 1];
        let u = &mut u[..d];
        let c = &m0_inv[..d];
        for i in 0..d {
            let row = &m0_inv[i * d..(i + 1) * d];
            u[i] = if full {
                let wc = w * row[0];
                row.iter()
                    .zip(c)
                    .zip(r.iter())
                    .map(|((m, cj), v)| (m - wc * cj) * v)
                    .sum()
            } else {
                row.iter().zip(r.iter()).map(|(m, v)| m * v).sum()
            };
        }
        let (rate, acc) = dy.split_at_mut(d);
        rate.copy_from_slice(qd);
        acc.copy_from_slice(u);
    }
}

/// The largest number of modes: the right-hand side keeps its forces in a stack array this long.
pub const MAX_MODES: usize = 15;

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    /// The rhs of the default equations, as the paper's equations alone compute them: rhs bits
    /// recorded from the equations without any option code, for n = 2 (the fast path) and n = 3,
    /// both variants (the full one with M(delta)^-1 assembled before it meets r): default options
    /// must reproduce them exactly.
    #[test]
    fn default_options_leave_rhs_bit_for_bit_unchanged() {
        let golden: [(usize, ModelVariant, &[u64]); 4] = [
            (
                2,
                ModelVariant::Paper,
                &[
                    0xbfc0fe2728c3b12a,
                    0xbfd2c4c18b778d19,
                    0xbfcdac95823c0686,
                    0x405d40cbb00319f4,
                    0xc07bf01f7a987172,
                    0xc0b57c063c758014,
                ],
            ),
            (
                2,
                ModelVariant::Full,
                &[
                    0xbfc0fe2728c3b12a,
                    0xbfd2c4c18b778d19,
                    0xbfcdac95823c0686,
                    0x405cbf324fd0e8a6,
                    0xc07bd97b7af23942,
                    0xc0b57c60afc81f38,
                ],
            ),
            (
                3,
                ModelVariant::Paper,
                &[
                    0xbfd2c4c18b778d19,
                    0xbfcdac95823c0686,
                    0x3f74a9321cf3e497,
                    0x3fce7a1293de2478,
                    0xc060ac21b9d96714,
                    0xc0a4dce3170a8fd2,
                    0x40b344f0e142266d,
                    0x40e56923c353ddca,
                ],
            ),
            (
                3,
                ModelVariant::Full,
                &[
                    0xbfd2c4c18b778d19,
                    0xbfcdac95823c0686,
                    0x3f74a9321cf3e497,
                    0x3fce7a1293de2478,
                    0xc060494020eafd38,
                    0xc0a4e62cbfa66810,
                    0x40b31248c7c37e39,
                    0x40e56cffee2c9c27,
                ],
            ),
        ];
        for (n, variant, bits) in golden {
            let a = [1.42, 4.11, 7.2];
            let p = ArmParams {
                a: a[..n].to_vec(),
                ..ArmParams::paper()
            };
            // Zero ratios given explicitly count as no damping.
            let explicit = PhysicsOptions {
                zeta: vec![0.0; n],
                ..PhysicsOptions::default()
            };
            for options in [PhysicsOptions::default(), explicit] {
                let mut d = ArmDynamics::with_options(&p, variant, &options).unwrap();
                d.torque = 1.75;
                let y: Vec<f64> = (0..2 * (n + 1))
                    .map(|i| ((i as f64 + 1.0) * 0.9).sin() * 0.3)
                    .collect();
                let mut dy = vec![0.0; y.len()];
                d.rhs(&y, &mut dy);
                let got: Vec<u64> = dy.iter().map(|v| v.to_bits()).collect();
                assert_eq!(got, bits, "n={n} {variant:?}");
            }
        }
    }

    /// The sized copies of the validity record's energy and spurious power are the generic sums,
    /// bit for bit (written here as the generic code computes them).
    #[test]
    fn energy_and_spurious_power_equal_the_generic_sums_bit_for_bit() {
        let a = [1.42, 4.11, 7.2];
        for n in [2, 3] {
            for variant in [ModelVariant::Paper, ModelVariant::Full] {
                let p = ArmParams {
                    a: a[..n].to_vec(),
                    ..ArmParams::paper()
                };
                let dyn_ = ArmDynamics::new(&p, variant).unwrap();
                let d = n + 1;
                for k in 0..20 {
                    let y: Vec<f64> = (0..2 * d)
                        .map(|i| ((i as f64 + 1.0) * 0.9 + k as f64).sin() * 0.3)
                        .collect();
                    let (q, qd) = y.split_at(d);
                    let delta = &q[1..];
                    let mut kinetic = 0.0;
                    for i in 0..d {
                        for j in 0..d {
                            kinetic += qd[i] * dyn_.m0[i * d + j] * qd[j];
                        }
                    }
                    kinetic += dyn_.rotary_increment(delta) * qd[0] * qd[0];
                    let energy = 0.5 * kinetic + 0.5 * dyn_.quad(&dyn_.k, delta, delta);
                    assert_eq!(
                        dyn_.energy(&y).to_bits(),
                        energy.to_bits(),
                        "n {n} {variant:?}"
                    );
                    let power = match variant {
                        ModelVariant::Full => 0.0,
                        ModelVariant::Paper => {
                            y[d] * y[d] * dyn_.quad(&dyn_.mw, &y[d + 1..], &y[1..d])
                        }
                    };
                    assert_eq!(dyn_.spurious_power(&y).to_bits(), power.to_bits());
                }
            }
        }
    }

    fn state(n: usize, seed: f64) -> Vec<f64> {
        (0..2 * (n + 1))
            .map(|i| ((i as f64 + 1.0) * seed).sin() * 0.1)
            .collect()
    }

    /// The Sherman-Morrison path against a direct solve with the assembled M(delta).
    #[test]
    fn accelerations_solve_the_assembled_equations() {
        let p = ArmParams::paper();
        let mats = ArmMatrices::new(&p);
        for variant in [ModelVariant::Paper, ModelVariant::Full] {
            let mut dynamics = ArmDynamics::new(&p, variant).unwrap();
            dynamics.torque = 3.5;
            let y = state(2, 0.7);
            let mut dy = vec![0.0; 6];
            dynamics.rhs(&y, &mut dy);
            let delta = DVector::from_column_slice(&y[1..3]);
            let delta_dot = DVector::from_column_slice(&y[4..6]);
            let theta_dot = y[3];
            let mut m = mats.mass.clone();
            let k = mats.stiffness_used(variant == ModelVariant::Paper);
            let mut rhs = DVector::zeros(3);
            rhs[0] = 3.5;
            let elastic = (&mats.mw * &delta) * theta_dot.powi(2) - &k * &delta;
            rhs.rows_mut(1, 2).copy_from(&elastic);
            if variant == ModelVariant::Full {
                m[(0, 0)] += (delta.transpose() * &mats.mw * &delta)[0];
                rhs[0] -= 2.0 * theta_dot * (delta.transpose() * &mats.mw * &delta_dot)[0];
            }
            let want = m.lu().solve(&rhs).unwrap();
            for i in 0..3 {
                assert!(
                    (dy[3 + i] - want[i]).abs() < 1e-12 * want[i].abs().max(1.0),
                    "{variant:?} {i}"
                );
                assert_eq!(dy[i], y[3 + i]);
            }
        }
    }

    /// Lagrange's equations from the energy, by finite differences of T - V, give the same forces.
    #[test]
    fn full_model_is_the_euler_lagrange_system_of_its_energy() {
        euler_lagrange_check(&PhysicsOptions::default(), None);
    }

    /// With geometric stiffening and gravity (conservative options) the full model is still the
    /// Euler-Lagrange system of its energy: T gains -1/2 theta'^2 delta^T Kg delta, V gains V_g.
    #[test]
    fn full_model_with_stiffening_and_gravity_is_euler_lagrange() {
        euler_lagrange_check(
            &PhysicsOptions {
                geometric_stiffening: true,
                zeta: vec![],
                g: 9.81,
            },
            Some(15.0),
        );
    }

    /// `spin` overrides theta' (a fast hub makes the theta'^2 Kg terms count).
    fn euler_lagrange_check(options: &PhysicsOptions, spin: Option<f64>) {
        let p = ArmParams::paper();
        let dynamics = ArmDynamics::with_options(&p, ModelVariant::Full, options).unwrap();
        let mut y = state(2, 1.3);
        if let Some(w) = spin {
            y[3] = w;
        }
        let mut dy = vec![0.0; 6];
        dynamics.rhs(&y, &mut dy);
        // d/dt (dL/dq') - dL/dq = 0 along the motion: check with q'' from rhs.
        let lag = |q: &[f64], qd: &[f64]| {
            let mut yy = q.to_vec();
            yy.extend_from_slice(qd);
            let potential = 0.5 * dynamics.quad(&dynamics.k, &q[1..], &q[1..])
                + dynamics.gravity_potential(&yy);
            let kinetic = dynamics.energy(&yy) - potential;
            kinetic - potential
        };
        let (q, qd) = y.split_at(3);
        let qdd = &dy[3..];
        let h = 1e-4;
        for i in 0..3 {
            let dl_dqd = |q: &[f64], qd: &[f64]| {
                let mut a = qd.to_vec();
                let mut b = qd.to_vec();
                a[i] += h;
                b[i] -= h;
                (lag(q, &a) - lag(q, &b)) / (2.0 * h)
            };
            // Total time derivative of dL/dq'_i along (q', q''), by a step in time.
            let dt = 1e-4;
            let fwd_q: Vec<f64> = q.iter().zip(qd).map(|(a, b)| a + dt * b).collect();
            let fwd_qd: Vec<f64> = qd.iter().zip(qdd).map(|(a, b)| a + dt * b).collect();
            let bwd_q: Vec<f64> = q.iter().zip(qd).map(|(a, b)| a - dt * b).collect();
            let bwd_qd: Vec<f64> = qd.iter().zip(qdd).map(|(a, b)| a - dt * b).collect();
            let ddt = (dl_dqd(&fwd_q, &fwd_qd) - dl_dqd(&bwd_q, &bwd_qd)) / (2.0 * dt);
            let mut qa = q.to_vec();
            let mut qb = q.to_vec();
            qa[i] += h;
            qb[i] -= h;
            let dl_dq = (lag(&qa, qd) - lag(&qb, qd)) / (2.0 * h);
            assert!(
                (ddt - dl_dq).abs() < 1e-6 * dl_dq.abs().max(1.0),
                "coordinate {i}: {ddt} vs {dl_dq}"
            );
        }
    }

    #[test]
    fn tip_position_is_a_rotation_of_the_deflected_tip() {
        let dynamics = ArmDynamics::new(&ArmParams::paper(), ModelVariant::Paper).unwrap();
        let mut y = vec![0.0; 6];
        y[0] = std::f64::consts::FRAC_PI_2;
        y[1] = 0.01;
        let w = dynamics.tip_deflection(&y);
        let (x, yy) = dynamics.tip_position(&y);
        assert!((w - 0.01 * 1.600_224_319).abs() < 1e-9);
        assert!((x + w).abs() < 1e-15 && (yy - 1.2).abs() < 1e-15);
    }
}
