//! Exact partial derivatives of the controller laws with respect to the controller's inputs, for
//! FMI's directional derivatives.
//!
//! Without options both laws are linear (and homogeneous) in the inputs
//! x = (theta_ref, theta_ref_dot, theta_ref_ddot, theta, theta_dot, delta[1..n], delta_dot[1..n]):
//!
//!   T_slow = M11 v,  v = theta_ref_ddot + k_v (theta_ref_dot - theta_dot) + k_p (theta_ref - theta)
//!   T_fast = -sum_i k_pf_i (k_i delta_i - g_i T_slow) + k_vf_i epsilon k_i delta_dot_i
//!
//! (g = H22^-1 H21, `zeta_bar_gain`; T_fast is `fast_torque(computed_torque(..), ..)`, so it
//! depends on the reference and the hub state through T_bar = T_slow), and their gradients are
//! constants of the design. With the plant options (`plant_terms`) T_slow = M11 v + grav0(theta,
//! delta) and T_fast = -k_pf . K (delta - delta_bar) - k_vf . epsilon K delta_dot, where
//! K_eff delta_bar = h M11 v - g cos theta G (grav0 cancels in T_bar - grav0, so delta_bar does
//! not depend on delta). K is the design's stiffness (diagonal K_d for the paper's equations,
//! coupled for the full model's, where T_fast has the gradient -K k_pf, -epsilon K k_vf in
//! delta and delta_dot). With w = K k_pf and lambda = K_eff^-1 w (K_eff symmetric):
//!
//!   d(w . delta_bar) = lambda . (h d(M11 v) + g sin theta G dtheta - dK_eff delta_bar),
//!   dK_eff = -2 theta_dot (Mw - Kg) dtheta_dot - g cos theta Gg dtheta,
//!
//! the derivative of K_eff^-1 b being -K_eff^-1 dK_eff K_eff^-1 b; without stiffening
//! K_eff = K and lambda = k_pf. The controller FMU's outputs: torque_slow = T_slow,
//! torque_fast = T_fast (0 under the computed-torque law), and torque = T_slow + T_fast for the
//! composite law, T_slow for the computed-torque law.

use super::composite::{split_inputs, CompositeDesign};
use super::plant_terms::{cholesky_solve, QuasiSteadyError};
use crate::arm::dynamics::MAX_MODES;

impl CompositeDesign {
    /// Number of controller inputs the gradients cover: 5 + 2n.
    pub fn input_len(&self) -> usize {
        5 + 2 * self.n
    }

    /// The exact gradients of T_slow (`computed_torque`) and of T_fast (`fast_torque` with
    /// t_bar = `computed_torque`, the chain through T_bar included) with respect to the inputs
    /// (theta_ref, theta_ref_dot, theta_ref_ddot, theta, theta_dot, delta[1..n], delta_dot[1..n])
    /// at the input vector `x` (which the paper's laws, being linear, do not read).
    /// Allocation-free; writes the first 5 + 2n entries of each slice and panics if `x` or
    /// either slice is shorter. Fails where `fast_torque` fails; `out_slow` is written then too
    /// (the slow law has no quasi-steady deflection to miss).
    pub fn torque_gradients(
        &self,
        x: &[f64],
        out_slow: &mut [f64],
        out_fast: &mut [f64],
    ) -> Result<(), QuasiSteadyError> {
        let n = self.n;
        let len = self.input_len();
        assert!(
            out_slow.len() >= len && out_fast.len() >= len && x.len() >= len,
            "the inputs and gradients need 5 + 2n = {len} entries"
        );
        let (out_slow, out_fast) = (&mut out_slow[..len], &mut out_fast[..len]);
        let (m11, k_p, k_v) = (self.m11, self.params.k_p, self.params.k_v);
        // d(M11 v) / dx, also the whole slow gradient without gravity.
        let rigid = [m11 * k_p, m11 * k_v, m11, -m11 * k_p, -m11 * k_v];
        out_slow[..5].copy_from_slice(&rigid);
        out_slow[5..].fill(0.0);
        if self.is_coupled() {
            for i in 0..n {
                out_fast[5 + i] = -self.k_pf_delta[i];
                out_fast[5 + n + i] = -self.k_vf_delta[i];
            }
        } else {
            for i in 0..n {
                let k_i = self.spring_constants[i];
                out_fast[5 + i] = -self.k_pf[i] * k_i;
                out_fast[5 + n + i] = -self.k_vf[i] * self.epsilon * k_i;
            }
        }
        if self.plant.is_paper() {
            // d T_fast / d T_bar = sum_i k_pf_i g_i.
            let through_t_bar: f64 = self
                .k_pf
                .iter()
                .zip(&self.zeta_bar_gain)
                .map(|(k, g)| k * g)
                .sum();
            for (f, s) in out_fast[..5].iter_mut().zip(&out_slow[..5]) {
                *f = through_t_bar * s;
            }
            return Ok(());
        }
        let plant = &self.plant;
        let (reference, state) = split_inputs(x, n);
        let (theta, theta_dot) = (state.theta, state.theta_dot);
        out_slow[3] += plant.gravity_torque_gradient(theta, state.delta, &mut out_slow[5..5 + n]);
        // lambda = K_eff^-1 K_d k_pf; the terms of dK_eff need delta_bar too.
        let mut lambda = [0.0; MAX_MODES];
        for i in 0..n {
            lambda[i] = match self.is_coupled() {
                true => self.k_pf_delta[i],
                false => self.spring_constants[i] * self.k_pf[i],
            };
        }
        let (mut d_theta, mut d_theta_dot) = (0.0, 0.0);
        if plant.stiffening {
            let mut l = [0.0; MAX_MODES * MAX_MODES];
            let mut delta_bar = [0.0; MAX_MODES];
            let t_bar = self.computed_torque(reference, &state);
            self.quasi_steady_factored(t_bar, &state, &mut delta_bar, &mut l)?;
            cholesky_solve(n, &l, &mut lambda[..n]);
            let (lambda, delta_bar) = (&lambda[..n], &delta_bar[..n]);
            d_theta_dot = 2.0 * theta_dot * plant.form(&plant.centrifugal, lambda, delta_bar);
            d_theta =
                plant.g * theta.cos() * plant.form(&plant.gravity_geometric, lambda, delta_bar);
        } else {
            // K_eff = K (symmetric): lambda = k_pf.
            lambda[..n].copy_from_slice(&self.k_pf);
        }
        let lambda = &lambda[..n];
        let through_r0: f64 = lambda
            .iter()
            .zip(&self.zeta_bar_gain)
            .map(|(a, b)| a * b)
            .sum();
        let load: f64 = lambda
            .iter()
            .zip(&plant.gravity_delta)
            .map(|(a, b)| a * b)
            .sum();
        for (f, r) in out_fast[..5].iter_mut().zip(&rigid) {
            *f = through_r0 * r;
        }
        out_fast[3] += plant.g * theta.sin() * load + d_theta;
        out_fast[4] += d_theta_dot;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::arm::{ArmMatrices, ArmParams};
    use crate::control::composite::{split_inputs, CompositeDesign, ControlParams};

    fn design(a: &[f64]) -> CompositeDesign {
        let params = ArmParams {
            a: a.to_vec(),
            ..ArmParams::paper()
        };
        CompositeDesign::new(&ArmMatrices::new(&params), &ControlParams::paper()).unwrap()
    }

    /// (T_slow, T_fast) at the input vector x, by the laws themselves.
    fn torques(d: &CompositeDesign, x: &[f64]) -> (f64, f64) {
        let (reference, state) = split_inputs(x, d.n);
        let slow = d.computed_torque(reference, &state);
        let fast = d.fast_torque(slow, &state).unwrap();
        let composite = d.composite(reference, &state).unwrap();
        assert!((composite - (slow + fast)).abs() <= 1e-12 * slow.abs());
        (slow, fast)
    }

    fn inputs(n: usize, k: usize) -> Vec<f64> {
        let mut x = vec![0.7, -0.3, 1.9, 0.55, 0.2];
        for j in 0..n {
            x.push(0.01 * ((j + k) as f64 + 1.3).sin());
        }
        for j in 0..n {
            x.push(0.2 * ((j + 2 * k) as f64 + 0.4).cos());
        }
        x
    }

    fn rel_err(got: &[f64], want: &[f64]) -> f64 {
        let diff: f64 = got.iter().zip(want).map(|(a, b)| (a - b).powi(2)).sum();
        let size: f64 = want.iter().map(|b| b * b).sum();
        (diff / size).sqrt()
    }

    /// Central differences of computed_torque and fast_torque(computed_torque) in each input
    /// (exact up to round-off, the laws being linear), at several input points.
    #[test]
    fn torque_gradients_match_central_differences() {
        let mut worst: f64 = 0.0;
        for a in [&[1.42, 4.11][..], &[1.42, 4.11, 7.2][..]] {
            let d = design(a);
            let n = d.n;
            let len = d.input_len();
            assert_eq!(len, 5 + 2 * n);
            let mut slow = vec![f64::NAN; len];
            let mut fast = vec![f64::NAN; len];
            for k in 0..3 {
                let x = inputs(n, k);
                d.torque_gradients(&x, &mut slow, &mut fast).unwrap();
                let mut fd_slow = vec![0.0; len];
                let mut fd_fast = vec![0.0; len];
                for i in 0..len {
                    let h = 1e-3 * x[i].abs().max(1e-2);
                    let (mut xp, mut xm) = (x.clone(), x.clone());
                    xp[i] += h;
                    xm[i] -= h;
                    let (sp, fp) = torques(&d, &xp);
                    let (sm, fm) = torques(&d, &xm);
                    fd_slow[i] = (sp - sm) / (2.0 * h);
                    fd_fast[i] = (fp - fm) / (2.0 * h);
                }
                let (es, ef) = (rel_err(&slow, &fd_slow), rel_err(&fast, &fd_fast));
                worst = worst.max(es).max(ef);
                assert!(es < 1e-9 && ef < 1e-9, "n={n} point {k}: {es:e} {ef:e}");
                // The slow law does not read the deflections.
                assert!(slow[5..].iter().all(|&g| g == 0.0));
            }
        }
        eprintln!("torque_gradients: worst relative error {worst:e}");
    }

    /// Linear and homogeneous: the gradient dotted with the inputs reproduces the torques.
    #[test]
    fn torque_gradients_reproduce_the_laws() {
        for a in [&[1.42, 4.11][..], &[1.42, 4.11, 7.2][..]] {
            let d = design(a);
            let len = d.input_len();
            let mut slow = vec![0.0; len + 2];
            let mut fast = vec![0.0; len + 2];
            slow[len..].fill(9.0);
            for k in 0..3 {
                let x = inputs(d.n, k);
                d.torque_gradients(&x, &mut slow, &mut fast).unwrap();
                assert_eq!(slow[len..], [9.0, 9.0]);
                let (ts, tf) = torques(&d, &x);
                let dot = |g: &[f64]| -> (f64, f64) {
                    let terms = g.iter().zip(&x).map(|(g, x)| g * x);
                    (terms.clone().sum(), terms.map(f64::abs).sum())
                };
                let ((gs, ss), (gf, sf)) = (dot(&slow[..len]), dot(&fast[..len]));
                assert!((gs - ts).abs() <= 1e-13 * ss, "slow {gs} vs {ts}");
                assert!((gf - tf).abs() <= 1e-13 * sf, "fast {gf} vs {tf}");
            }
        }
    }
}
