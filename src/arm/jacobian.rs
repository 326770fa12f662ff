//! Exact (forward-mode, analytic) derivatives of the equations of motion and of the plant's
//! outputs, for FMI's directional derivatives and for linearization.
//!
//! With the notation of `dynamics` (y = (theta, delta, theta', delta'), w = theta'), the seed
//! (d theta, d delta, dw, d delta') and a torque increment dT, differentiating M(delta) q'' = r gives
//!
//!   M(delta) d q'' = dr - dM q'',   dM = ds e0 e0^T,
//!   ds   = d delta^T Mw delta + delta^T Mw d delta                    (full model; 0 for the paper's)
//!   dr_0 = dT - dg1,  dg1 = 2 dw delta^T Mw delta' + 2 w (d delta^T Mw delta' + delta^T Mw d delta')
//!   dr_j = 2 w dw (Mw delta)_j + ((w^2 Mw - K) d delta)_j
//!
//! With the options (see `dynamics`): Mw stands for Mw - Kg under geometric stiffening (same
//! formulas), damping adds dr_j -= (C d delta')_j, and gravity
//!
//!   dr_0 += g (mg0 sin theta + cos theta G^T delta) d theta + g sin theta G^T d delta,
//!   dr_j += g sin theta G_j d theta;
//!
//! and with stiffening under gravity (s2 = delta^T Gg delta)
//!
//!   dr_0 += 1/2 g (-sin theta s2 d theta + cos theta ds2),
//!   dr_j += g (cos theta (Gg delta)_j d theta + sin theta (Gg d delta)_j);
//!
//! and M(delta)^-1 is applied with the same Sherman-Morrison update as the right-hand side. The
//! bilinear forms are written without assuming Mw or K symmetric (they are, to round-off), so the
//! derivative is that of the function `rhs` evaluates, whatever the matrices.

use super::dynamics::{ArmDynamics, MAX_MODES};
use super::params::ModelVariant;
use crate::integrator::OdeSystem;
use nalgebra::{DMatrix, DVector};

/// The plant outputs that depend on the state (none depends on the torque).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmOutput {
    /// `ArmDynamics::tip_position(y).0`
    TipX,
    /// `ArmDynamics::tip_position(y).1`
    TipY,
    /// `ArmDynamics::tip_deflection`
    TipDeflection,
    /// `ArmDynamics::energy`
    Energy,
    /// `ArmDynamics::angular_momentum`
    AngularMomentum,
}

impl ArmOutput {
    pub const ALL: [ArmOutput; 5] = [
        ArmOutput::TipX,
        ArmOutput::TipY,
        ArmOutput::TipDeflection,
        ArmOutput::Energy,
        ArmOutput::AngularMomentum,
    ];
}

/// a . x over the length of a.
#[inline(always)]
fn tip_like(a: &[f64], x: &[f64]) -> f64 {
    a.iter().zip(x).map(|(p, v)| p * v).sum()
}

/// x^T A z for an n x n row-major A.
#[inline(always)]
fn bilinear(n: usize, a: &[f64], x: &[f64], z: &[f64]) -> f64 {
    let mut acc = 0.0;
    for j in 0..n {
        let row = &a[j * n..(j + 1) * n];
        acc += x[j] * row.iter().zip(&z[..n]).map(|(r, v)| r * v).sum::<f64>();
    }
    acc
}

impl ArmDynamics {
    /// out = (d rhs / d y) dy_seed + (d rhs / d T) dtorque at the state y and the current torque:
    /// the exact directional derivative of `OdeSystem::rhs`, for any number of modes and both
    /// variants. Allocation-free (stack arrays of MAX_MODES + 1), O(n^2). `y`, `dy_seed` and
    /// `out` must hold at least `state_len()` entries (it panics on a shorter slice); only that
    /// many are read or written.
    pub fn rhs_directional(&self, y: &[f64], dy_seed: &[f64], dtorque: f64, out: &mut [f64]) {
        // As in `rhs`: the FMU's two-mode case gets a copy with the size known at compile time.
        match self.n {
            2 => self.rhs_directional_n(2, y, dy_seed, dtorque, out),
            n => self.rhs_directional_n(n, y, dy_seed, dtorque, out),
        }
    }

    #[inline(always)]
    fn rhs_directional_n(&self, n: usize, y: &[f64], seed: &[f64], dtorque: f64, out: &mut [f64]) {
        let d = n + 1;
        let y = &y[..2 * d];
        let seed = &seed[..2 * d];
        let out = &mut out[..2 * d];

        // The accelerations themselves (dM q'' needs q''_0), bit for bit those of `rhs`.
        let mut base = [0.0f64; 2 * (MAX_MODES + 1)];
        self.rhs(y, &mut base[..2 * d]);
        let acc0 = base[d];

        let (q, qd) = y.split_at(d);
        let (delta, w, delta_dot) = (&q[1..], qd[0], &qd[1..]);
        let (dq, dqd) = seed.split_at(d);
        let (d_delta, dw, d_delta_dot) = (&dq[1..], dqd[0], &dqd[1..]);

        // d(q') = the velocity part of the seed.
        out[..d].copy_from_slice(dqd);

        let mw = &self.mw[..n * n];
        let k = &self.k[..n * n];
        let m0_inv = &self.m0_inv[..d * d];
        let full = self.variant == ModelVariant::Full;

        let mut scratch = [0.0f64; MAX_MODES + 1];
        let dr = &mut scratch[..d];
        let (s, ds) = if full {
            let g = bilinear(n, mw, delta, delta_dot);
            let dg = bilinear(n, mw, d_delta, delta_dot) + bilinear(n, mw, delta, d_delta_dot);
            dr[0] = dtorque - 2.0 * (dw * g + w * dg);
            let s = bilinear(n, mw, delta, delta);
            let ds = bilinear(n, mw, d_delta, delta) + bilinear(n, mw, delta, d_delta);
            (s, ds)
        } else {
            dr[0] = dtorque;
            (0.0, 0.0)
        };
        // dM q'' = ds q''_0 e0 moves to the right-hand side.
        dr[0] -= ds * acc0;

        let w2 = w * w;
        let two_w_dw = 2.0 * w * dw;
        for j in 0..n {
            let mw_row = &mw[j * n..(j + 1) * n];
            let k_row = &k[j * n..(j + 1) * n];
            let mut mw_delta = 0.0;
            let mut stiff = 0.0;
            for kk in 0..n {
                mw_delta += mw_row[kk] * delta[kk];
                stiff += (w2 * mw_row[kk] - k_row[kk]) * d_delta[kk];
            }
            dr[j + 1] = two_w_dw * mw_delta + stiff;
        }
        if self.damped {
            let c = &self.damping[..n * n];
            for j in 0..n {
                let row = &c[j * n..(j + 1) * n];
                dr[j + 1] -= row.iter().zip(d_delta_dot).map(|(a, b)| a * b).sum::<f64>();
            }
        }
        if self.g != 0.0 {
            let gd = &self.gravity_delta[..n];
            let load: f64 = gd.iter().zip(delta).map(|(a, b)| a * b).sum();
            let d_load: f64 = gd.iter().zip(d_delta).map(|(a, b)| a * b).sum();
            let (sn, cs) = q[0].sin_cos();
            let dth = dq[0];
            dr[0] += self.g * ((self.gravity_theta * sn + cs * load) * dth + sn * d_load);
            for j in 0..n {
                dr[j + 1] += self.g * sn * gd[j] * dth;
            }
            if self.gravity_stiffening {
                let gg = &self.gravity_geometric[..n * n];
                let (mut s2, mut ds2) = (0.0, 0.0);
                for j in 0..n {
                    let row = &gg[j * n..(j + 1) * n];
                    let gg_delta: f64 = row.iter().zip(delta).map(|(a, b)| a * b).sum();
                    let gg_d_delta: f64 = row.iter().zip(d_delta).map(|(a, b)| a * b).sum();
                    s2 += delta[j] * gg_delta;
                    ds2 += d_delta[j] * gg_delta + delta[j] * gg_d_delta;
                    dr[j + 1] += self.g * (cs * gg_delta * dth + sn * gg_d_delta);
                }
                dr[0] += 0.5 * self.g * (cs * ds2 - sn * s2 * dth);
            }
        }

        // d q'' = M(delta)^-1 dr: M0^-1 dr, then the rank-one correction exactly as in `rhs`.
        let dacc = &mut out[d..];
        for i in 0..d {
            let row = &m0_inv[i * d..(i + 1) * d];
            dacc[i] = row.iter().zip(dr.iter()).map(|(m, v)| m * v).sum();
        }
        if s != 0.0 {
            let c0 = m0_inv[0];
            let factor = s * dacc[0] / (1.0 + s * c0);
            for i in 0..d {
                dacc[i] -= factor * m0_inv[i * d];
            }
        }
    }

    /// The full Jacobians A = d rhs / d y (state_len x state_len) and B = d rhs / d T at the state
    /// y and the current torque, one `rhs_directional` per unit seed. Allocates; for tests and
    /// linearization, not for the FMU's hot path.
    pub fn jacobian(&self, y: &[f64]) -> (DMatrix<f64>, DVector<f64>) {
        let m = self.state_len();
        let mut a = DMatrix::zeros(m, m);
        let mut seed = vec![0.0; m];
        let mut col = vec![0.0; m];
        for j in 0..m {
            seed[j] = 1.0;
            self.rhs_directional(y, &seed, 0.0, &mut col);
            a.column_mut(j).copy_from_slice(&col);
            seed[j] = 0.0;
        }
        self.rhs_directional(y, &seed, 1.0, &mut col);
        (a, DVector::from_vec(col))
    }

    /// The value of one output, by the functions the FMU reports it with.
    pub fn output(&self, which: ArmOutput, y: &[f64]) -> f64 {
        match which {
            ArmOutput::TipX => self.tip_position(y).0,
            ArmOutput::TipY => self.tip_position(y).1,
            ArmOutput::TipDeflection => self.tip_deflection(y),
            ArmOutput::Energy => self.energy(y),
            ArmOutput::AngularMomentum => self.angular_momentum(y),
        }
    }

    /// The exact directional derivative (d output / d y) dy_seed of one output at the state y.
    /// Allocation-free; the outputs do not depend on the torque. `y` and `dy_seed` must hold at
    /// least `state_len()` entries (it panics on shorter ones).
    pub fn output_directional(&self, which: ArmOutput, y: &[f64], dy_seed: &[f64]) -> f64 {
        let n = self.n;
        let d = n + 1;
        let (q, qd) = y[..2 * d].split_at(d);
        let (dq, dqd) = dy_seed[..2 * d].split_at(d);
        let (delta, d_delta) = (&q[1..], &dq[1..]);
        let full = self.variant == ModelVariant::Full;
        // w(L) and its increment.
        let tip = |x: &[f64]| -> f64 { self.phi_tip.iter().zip(x).map(|(p, v)| p * v).sum() };
        // s = delta^T Mw delta (full model) and ds.
        let rotary = || -> (f64, f64) {
            if full {
                let mw = &self.mw[..n * n];
                (
                    bilinear(n, mw, delta, delta),
                    bilinear(n, mw, d_delta, delta) + bilinear(n, mw, delta, d_delta),
                )
            } else {
                (0.0, 0.0)
            }
        };
        match which {
            ArmOutput::TipDeflection => tip(d_delta),
            ArmOutput::TipX | ArmOutput::TipY => {
                // (x, y) = (L c - w s, L s + w c), c = cos theta, s = sin theta.
                let (wl, dwl) = (tip(delta), tip(d_delta));
                let (sn, cs) = q[0].sin_cos();
                let dth = dq[0];
                if which == ArmOutput::TipX {
                    -self.l * sn * dth - dwl * sn - wl * cs * dth
                } else {
                    self.l * cs * dth + dwl * cs - wl * sn * dth
                }
            }
            ArmOutput::Energy => {
                // E = 1/2 q'^T M0 q' + 1/2 s theta'^2 + 1/2 delta^T K delta.
                let mut kinetic = 0.0;
                for i in 0..d {
                    for j in 0..d {
                        let m = self.m0[i * d + j];
                        kinetic += dqd[i] * m * qd[j] + qd[i] * m * dqd[j];
                    }
                }
                let (s, ds) = rotary();
                let w = qd[0];
                kinetic += ds * w * w + 2.0 * s * w * dqd[0];
                let k = &self.k[..n * n];
                let elastic = bilinear(n, k, d_delta, delta) + bilinear(n, k, delta, d_delta);
                // V_g = g (mg0 sin theta + cos theta G^T delta).
                let gravity = if self.g != 0.0 {
                    let load = tip_like(&self.gravity_delta, delta);
                    let d_load = tip_like(&self.gravity_delta, d_delta);
                    let (sn, cs) = q[0].sin_cos();
                    let mut dv =
                        self.g * ((self.gravity_theta * cs - sn * load) * dq[0] + cs * d_load);
                    if self.gravity_stiffening {
                        // -1/2 g sin theta delta^T Gg delta.
                        let gg = &self.gravity_geometric[..n * n];
                        let s2 = bilinear(n, gg, delta, delta);
                        let ds2 = bilinear(n, gg, d_delta, delta) + bilinear(n, gg, delta, d_delta);
                        dv -= 0.5 * self.g * (cs * s2 * dq[0] + sn * ds2);
                    }
                    dv
                } else {
                    0.0
                };
                0.5 * kinetic + 0.5 * elastic + gravity
            }
            ArmOutput::AngularMomentum => {
                // L = (M0 q')_0 + s theta'.
                let row0: f64 = (0..d).map(|j| self.m0[j] * dqd[j]).sum();
                let (s, ds) = rotary();
                row0 + ds * qd[0] + s * dqd[0]
            }
        }
    }
}

impl ArmDynamics {
    /// The exact directional derivative of `tip_velocity`: L d theta' + phi_tip . d delta'.
    pub fn tip_velocity_directional(&self, y: &[f64], dy_seed: &[f64]) -> f64 {
        let _ = y;
        let d = self.n + 1;
        self.l * dy_seed[d] + tip_like(&self.phi_tip, &dy_seed[d + 1..2 * d])
    }

    /// The exact directional derivative of `tip_acceleration_now` along the state seed and a
    /// torque increment `dtorque` (the tip acceleration feeds through the torque, unlike the
    /// other outputs): with a = L theta'' + phi_tip . delta'' - theta'^2 phi_tip . delta,
    /// da = L d theta'' + phi_tip . d delta'' - 2 theta' d theta' w(L) - theta'^2 d w(L), the
    /// d q'' from `rhs_directional`. Allocation-free.
    pub fn tip_acceleration_directional(&self, y: &[f64], dy_seed: &[f64], dtorque: f64) -> f64 {
        let m = self.state_len();
        let d = self.n + 1;
        let mut dacc = [0.0f64; 2 * (MAX_MODES + 1)];
        self.rhs_directional(y, dy_seed, dtorque, &mut dacc[..m]);
        let w = y[d];
        let (wl, dwl) = (
            tip_like(&self.phi_tip, &y[1..d]),
            tip_like(&self.phi_tip, &dy_seed[1..d]),
        );
        self.l * dacc[d] + tip_like(&self.phi_tip, &dacc[d + 1..m])
            - 2.0 * w * dy_seed[d] * wl
            - w * w * dwl
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::{ArmMatrices, ArmParams, PhysicsOptions};
    use crate::control::eig::eigenvalues;

    /// xorshift64*: deterministic, dependency-free.
    pub(crate) struct Rng(u64);

    impl Rng {
        pub(crate) fn new(seed: u64) -> Self {
            Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
        }
        /// Uniform in [-1, 1).
        pub(crate) fn sym(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let u = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
            2.0 * (u as f64 / (1u64 << 53) as f64) - 1.0
        }
    }

    /// The paper's arm with n modes: the paper's a_1, a_2, then further distinct eigenvalues.
    pub(crate) fn params(n: usize) -> ArmParams {
        let a = [1.42, 4.11, 7.2, 10.3, 13.4];
        ArmParams {
            a: a[..n].to_vec(),
            ..ArmParams::paper()
        }
    }

    const MODES: [usize; 4] = [1, 2, 3, 5];
    const VARIANTS: [ModelVariant; 2] = [ModelVariant::Paper, ModelVariant::Full];
    /// Both variants, each without and with every option of `options_on`.
    const CASES: [(ModelVariant, bool); 4] = [
        (ModelVariant::Paper, false),
        (ModelVariant::Paper, true),
        (ModelVariant::Full, false),
        (ModelVariant::Full, true),
    ];

    /// Stiffening, unequal damping ratios (some large, so C is far from negligible) and gravity.
    pub(crate) fn options_on(n: usize) -> PhysicsOptions {
        PhysicsOptions {
            geometric_stiffening: true,
            zeta: [0.02, 0.3, 0.05, 0.5, 0.01][..n].to_vec(),
            g: 9.81,
        }
    }

    /// A random state; `spin` is the scale of theta' (large values make the centrifugal and
    /// Coriolis terms dominate).
    fn random_state(rng: &mut Rng, n: usize, spin: f64) -> Vec<f64> {
        let d = n + 1;
        let mut y = vec![0.0; 2 * d];
        y[0] = 3.0 * rng.sym();
        y[d] = spin * (0.5 + 0.5 * rng.sym().abs());
        for j in 0..n {
            // Higher modes deflect less, as they do in motion.
            let scale = 0.05 / (j + 1) as f64;
            y[1 + j] = scale * (0.3 + 0.7 * rng.sym().abs()).copysign(rng.sym());
            y[d + 1 + j] = 20.0 * scale * rng.sym();
        }
        y
    }

    /// The typical size of each state variable, to scale seeds and steps.
    fn scales(y: &[f64]) -> Vec<f64> {
        y.iter().map(|v| v.abs().max(1e-2)).collect()
    }

    fn norm(v: &[f64]) -> f64 {
        v.iter().map(|x| x * x).sum::<f64>().sqrt()
    }

    fn rel_err(got: &[f64], want: &[f64]) -> f64 {
        let diff: Vec<f64> = got.iter().zip(want).map(|(a, b)| a - b).collect();
        norm(&diff) / norm(want).max(f64::MIN_POSITIVE)
    }

    /// The central difference of f at t = 0 with step h.
    fn central(h: f64, f: impl Fn(f64) -> Vec<f64>) -> Vec<f64> {
        let (fp, fm) = (f(h), f(-h));
        fp.iter()
            .zip(&fm)
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect()
    }

    fn rhs_at(dynamics: &ArmDynamics, y: &[f64], torque: f64) -> Vec<f64> {
        let mut dyn2 = dynamics.clone();
        dyn2.torque = torque;
        let mut out = vec![0.0; y.len()];
        dyn2.rhs(y, &mut out);
        out
    }

    /// Central difference of rhs along (seed, dtorque), step h (seeds are scaled to the variables).
    fn rhs_central(
        dynamics: &ArmDynamics,
        y: &[f64],
        seed: &[f64],
        dtorque: f64,
        h: f64,
    ) -> Vec<f64> {
        central(h, |t| {
            let yt: Vec<f64> = y.iter().zip(seed).map(|(a, s)| a + t * s).collect();
            rhs_at(dynamics, &yt, dynamics.torque + t * dtorque)
        })
    }

    fn arm(n: usize, variant: ModelVariant, torque: f64, on: bool) -> ArmDynamics {
        let options = if on {
            options_on(n)
        } else {
            PhysicsOptions::default()
        };
        let mut dynamics = ArmDynamics::with_options(&params(n), variant, &options).unwrap();
        dynamics.torque = torque;
        dynamics
    }

    /// Random states (moderate and fast spin), random seeds including the torque, every mode count
    /// and both variants: the analytic directional derivative against central differences of `rhs`.
    #[test]
    fn rhs_directional_matches_central_differences() {
        let mut rng = Rng::new(1);
        let mut worst: f64 = 0.0;
        for n in MODES {
            for (variant, on) in CASES {
                for (case, spin) in [0.5, 2.0, 15.0, 40.0].iter().enumerate() {
                    let dynamics = arm(n, variant, 4.0 * rng.sym() + 0.5, on);
                    let y = random_state(&mut rng, n, *spin);
                    let sc = scales(&y);
                    for _ in 0..4 {
                        let seed: Vec<f64> = sc.iter().map(|s| s * rng.sym()).collect();
                        let dtorque = 3.0 * rng.sym();
                        let mut got = vec![0.0; y.len()];
                        dynamics.rhs_directional(&y, &seed, dtorque, &mut got);
                        let want = rhs_central(&dynamics, &y, &seed, dtorque, 1e-6);
                        let e = rel_err(&got, &want);
                        worst = worst.max(e);
                        assert!(
                            e < 1e-7,
                            "n={n} {variant:?} on={on} case {case}: rel err {e:e}"
                        );
                    }
                }
            }
        }
        eprintln!("rhs_directional: worst relative error {worst:e}");
    }

    /// Every column of A and B against a central difference in that one variable, relative to the
    /// column's norm (so the small centrifugal and Coriolis columns are tested on their own).
    #[test]
    fn jacobian_columns_match_central_differences() {
        let mut rng = Rng::new(2);
        let mut worst: f64 = 0.0;
        for n in MODES {
            for (variant, on) in CASES {
                for spin in [1.0, 25.0] {
                    let dynamics = arm(n, variant, -2.5, on);
                    let y = random_state(&mut rng, n, spin);
                    let sc = scales(&y);
                    let m = y.len();
                    let (a, b) = dynamics.jacobian(&y);
                    for j in 0..=m {
                        let mut seed = vec![0.0; m];
                        let (dtorque, got): (f64, Vec<f64>) = if j < m {
                            seed[j] = sc[j];
                            (0.0, a.column(j).iter().map(|v| v * sc[j]).collect())
                        } else {
                            (1.0, b.iter().copied().collect())
                        };
                        // rhs is a polynomial of degree 2 in the velocities and linear in T, so
                        // central differences are exact there for any step: a unit one keeps
                        // the round-off of the large accelerations off the small columns.
                        let h = if j <= n { 1e-4 } else { 1.0 };
                        let want = rhs_central(&dynamics, &y, &seed, dtorque, h);
                        if norm(&want) == 0.0 {
                            // rhs does not read theta: its column is exactly zero.
                            assert!(got.iter().all(|&v| v == 0.0), "n={n} column {j}");
                            continue;
                        }
                        let e = rel_err(&got, &want);
                        worst = worst.max(e);
                        assert!(
                            e < 1e-7,
                            "n={n} {variant:?} on={on} spin {spin} column {j}: {e:e}"
                        );
                    }
                }
            }
        }
        eprintln!("jacobian columns: worst relative error {worst:e}");
    }

    /// Forward differences cannot see it, but the seed is linear: A v + B dT equals
    /// rhs_directional(v, dT) to round-off, and the directional derivative ignores entries of
    /// the buffers beyond state_len().
    #[test]
    fn jacobian_is_the_matrix_of_rhs_directional() {
        let mut rng = Rng::new(3);
        for n in MODES {
            for (variant, on) in CASES {
                let dynamics = arm(n, variant, 1.5, on);
                let y = random_state(&mut rng, n, 10.0);
                let m = y.len();
                let (a, b) = dynamics.jacobian(&y);
                let seed: Vec<f64> = (0..m).map(|_| rng.sym()).collect();
                let dtorque = rng.sym();
                let want = &a * DVector::from_column_slice(&seed) + &b * dtorque;
                let mut long_y = y.clone();
                long_y.extend([f64::NAN; 3]);
                let mut long_seed = seed.clone();
                long_seed.extend([f64::NAN; 3]);
                let mut got = vec![7.0; m + 3];
                dynamics.rhs_directional(&long_y, &long_seed, dtorque, &mut got);
                assert!(got[m..].iter().all(|&v| v == 7.0));
                assert!(rel_err(&got[..m], want.as_slice()) < 1e-13, "n={n}");
            }
        }
    }

    /// At rest with zero torque, A = [[0, I], [-M0^-1 blkdiag(0, K), 0]]: its eigenvalues are
    /// +-i times the free-swinging frequencies (an independent generalized symmetric eigenproblem)
    /// and a double zero for the rigid-body mode. B = M0^-1 e0 in the acceleration half.
    #[test]
    fn eigenvalues_at_rest_are_the_free_vibration_frequencies() {
        let mut worst: f64 = 0.0;
        for n in MODES {
            for variant in VARIANTS {
                let on = false;
                let dynamics = arm(n, variant, 0.0, on);
                let mats = ArmMatrices::new(&params(n));
                let omega = mats.free_frequencies(variant == ModelVariant::Paper);
                let y = vec![0.0; 2 * (n + 1)];
                let (a, b) = dynamics.jacobian(&y);
                let mut lambda = eigenvalues(&a).expect("the QR iteration converges");
                assert_eq!(lambda.len(), 2 * (n + 1));
                lambda.sort_by(|p, q| p.im.total_cmp(&q.im));
                let top = omega[n];
                // The double zero sits in the middle of the ordering by imaginary part.
                for z in &lambda[n..n + 2] {
                    let e = z.norm() / top;
                    worst = worst.max(e);
                    assert!(
                        e < 1e-9,
                        "n={n} {variant:?} on={on}: rigid-mode eigenvalue {z}"
                    );
                }
                for j in 1..=n {
                    for (z, sign) in [(lambda[n + 1 + j], 1.0), (lambda[n - j], -1.0)] {
                        let e = (z.re.powi(2) + (z.im - sign * omega[j]).powi(2)).sqrt() / omega[j];
                        worst = worst.max(e);
                        assert!(
                            e < 1e-9,
                            "n={n} {variant:?} on={on} mode {j}: {z} vs {}",
                            omega[j]
                        );
                    }
                }
                // B: the velocity half is zero, the acceleration half is the first column of M0^-1.
                let m0_inv = mats.mass.clone().try_inverse().unwrap();
                for i in 0..=n {
                    assert_eq!(b[i], 0.0);
                    let want = m0_inv[(i, 0)];
                    assert!((b[n + 1 + i] - want).abs() < 1e-12 * m0_inv[(0, 0)].abs());
                }
            }
        }
        eprintln!("eigenvalues at rest: worst relative error {worst:e}");
    }

    fn output_central(dynamics: &ArmDynamics, which: ArmOutput, y: &[f64], seed: &[f64]) -> f64 {
        central(1e-6, |t| {
            let yt: Vec<f64> = y.iter().zip(seed).map(|(a, s)| a + t * s).collect();
            vec![dynamics.output(which, &yt)]
        })[0]
    }

    /// The scaled gradient of each output (one unit seed per variable, times its scale) against
    /// central differences, norm-wise; and a random seed gives the gradient's dot product.
    #[test]
    fn output_directional_matches_central_differences() {
        let mut rng = Rng::new(4);
        let mut worst: f64 = 0.0;
        for n in MODES {
            for (variant, on) in CASES {
                for spin in [1.0, 30.0] {
                    let dynamics = arm(n, variant, 2.0, on);
                    let y = random_state(&mut rng, n, spin);
                    let sc = scales(&y);
                    let m = y.len();
                    for which in ArmOutput::ALL {
                        let mut got = vec![0.0; m];
                        let mut want = vec![0.0; m];
                        for j in 0..m {
                            let mut seed = vec![0.0; m];
                            seed[j] = sc[j];
                            got[j] = dynamics.output_directional(which, &y, &seed);
                            want[j] = output_central(&dynamics, which, &y, &seed);
                        }
                        let e = rel_err(&got, &want);
                        worst = worst.max(e);
                        assert!(e < 1e-7, "n={n} {variant:?} on={on} {which:?}: {e:e}");
                        let v: Vec<f64> = (0..m).map(|_| rng.sym()).collect();
                        let dir = dynamics.output_directional(
                            which,
                            &y,
                            &v.iter().zip(&sc).map(|(a, s)| a * s).collect::<Vec<_>>(),
                        );
                        let dot: f64 = got.iter().zip(&v).map(|(g, a)| g * a).sum();
                        assert!(
                            (dir - dot).abs() <= 1e-13 * norm(&got) * norm(&v),
                            "{which:?}"
                        );
                    }
                }
            }
        }
        eprintln!("output_directional: worst relative error {worst:e}");
    }

    /// Along the motion, dE/dt = (dE/dy) rhs(y) must be the hub's power T theta' (plus the paper
    /// truncation's spurious power), and dL/dt = T in both variants: the output derivatives
    /// composed with the flow, against the physics.
    #[test]
    fn energy_and_momentum_rates_along_the_flow_are_the_physical_ones() {
        let mut rng = Rng::new(5);
        for n in MODES {
            for (variant, on) in CASES {
                for spin in [1.0, 30.0] {
                    let torque = 5.0 * rng.sym();
                    let dynamics = arm(n, variant, torque, on);
                    let y = random_state(&mut rng, n, spin);
                    let f = rhs_at(&dynamics, &y, torque);
                    let d = n + 1;
                    let e_dot = dynamics.output_directional(ArmOutput::Energy, &y, &f);
                    // The hub's power, the paper truncation's, and the damping's loss (gravity is
                    // in E itself).
                    let want =
                        torque * y[d] + dynamics.spurious_power(&y) - dynamics.dissipated_power(&y);
                    assert_eq!(on, dynamics.dissipated_power(&y) > 0.0);
                    // Scale: the largest single power term, |K delta . delta'|.
                    let scale = norm(&f[d..]) * norm(&y[d..]) * dynamics.m0[0] + want.abs();
                    assert!(
                        (e_dot - want).abs() < 1e-12 * scale,
                        "n={n} {variant:?} on={on}: dE/dt {e_dot} vs {want}"
                    );
                    // dL/dt is the external torque: the hub's and gravity's, -dV_g/dtheta =
                    // -g (mg0 cos theta - sin theta G^T delta) (+ the stiffening part); damping
                    // is internal.
                    let load: f64 = (0..n).map(|j| dynamics.gravity_delta[j] * y[1 + j]).sum();
                    let mut weight =
                        -dynamics.g * (dynamics.gravity_theta * y[0].cos() - y[0].sin() * load);
                    if dynamics.gravity_stiffening {
                        // + 1/2 g cos theta delta^T Gg delta, the axial weight's share.
                        let gg = &dynamics.gravity_geometric;
                        let s2 = bilinear(n, gg, &y[1..d], &y[1..d]);
                        weight += 0.5 * dynamics.g * y[0].cos() * s2;
                    }
                    assert_eq!(on, weight != 0.0);
                    let l_dot = dynamics.output_directional(ArmOutput::AngularMomentum, &y, &f);
                    let scale = norm(&f[d..]) * dynamics.m0[0] + torque.abs() + weight.abs();
                    assert!(
                        (l_dot - torque - weight).abs() < 1e-12 * scale,
                        "n={n} {variant:?} on={on}: dL/dt {l_dot} vs {}",
                        torque + weight
                    );
                }
            }
        }
    }

    /// The tip's transverse velocity and acceleration (which feeds through the torque) against
    /// central differences in the state and the torque, with and without the options.
    #[test]
    fn tip_velocity_and_acceleration_derivatives_match_central_differences() {
        let mut rng = Rng::new(6);
        let mut worst: f64 = 0.0;
        for n in MODES {
            for (variant, on) in CASES {
                for spin in [1.0, 30.0] {
                    let dynamics = arm(n, variant, 3.0 * rng.sym(), on);
                    let y = random_state(&mut rng, n, spin);
                    let sc = scales(&y);
                    for _ in 0..3 {
                        let seed: Vec<f64> = sc.iter().map(|s| s * rng.sym()).collect();
                        let dtorque = 2.0 * rng.sym();
                        let step = |t: f64| -> (ArmDynamics, Vec<f64>) {
                            let mut d2 = dynamics.clone();
                            d2.torque += t * dtorque;
                            (d2, y.iter().zip(&seed).map(|(a, s)| a + t * s).collect())
                        };
                        let want_v = central(1e-6, |t| {
                            let (d2, yt) = step(t);
                            vec![d2.tip_velocity(&yt)]
                        })[0];
                        let got_v = dynamics.tip_velocity_directional(&y, &seed);
                        // Linear in the state: exact up to round-off.
                        assert!(
                            (got_v - want_v).abs() < 1e-8 * want_v.abs().max(1.0),
                            "n={n} {variant:?} on={on}: {got_v} vs {want_v}"
                        );
                        let want_a = central(1e-6, |t| {
                            let (d2, yt) = step(t);
                            vec![d2.tip_acceleration_now(&yt)]
                        })[0];
                        let got_a = dynamics.tip_acceleration_directional(&y, &seed, dtorque);
                        let e = (got_a - want_a).abs() / want_a.abs().max(1.0);
                        worst = worst.max(e);
                        assert!(e < 1e-6, "n={n} {variant:?} on={on}: {got_a} vs {want_a}");
                    }
                    // The torque alone moves the acceleration: B's image under the output map.
                    let zero = vec![0.0; y.len()];
                    assert!(dynamics.tip_acceleration_directional(&y, &zero, 1.0).abs() > 0.0);
                }
            }
        }
        eprintln!("tip acceleration derivative: worst relative error {worst:e}");
    }
}
