//! Mass, stiffness and centrifugal matrices of the assumed-modes model, integrated over the beam.
//!
//! With w(x, t) = sum_j phi_j(x/L) delta_j(t), a beam point at x moves at
//! |v|^2 = (w_t + x theta')^2 + theta'^2 w^2, and the payload (mass M_p, inertia J_p) sits at x = L
//! turning with theta + w_x(L). The kinetic energy is then
//!
//!   T = 1/2 (M11 + delta^T Mw delta) theta'^2 + theta' M1^T delta' + 1/2 delta'^T Mee delta'
//!
//! with, in xi = x/L (rho = m/L, primes on phi are d/dxi):
//!
//!   M11     = J_h + J_p + m L^2/3 + M_p L^2                                   (A.3)
//!   M1_j    = m L int xi phi_j + M_p L phi_j(1) + J_p phi_j'(1) / L            (A.4), (A.5)
//!   Mee_jk  = m int phi_j phi_k + M_p phi_j(1) phi_k(1) + J_p phi_j'(1) phi_k'(1) / L^2   (A.7)-(A.11)
//!   Mw_jk   = m int phi_j phi_k + M_p phi_j(1) phi_k(1)                        (A.14), (A.15)
//!   K_jk    = EI / L^3 int phi_j'' phi_k''                                      (A.16)
//!
//! The paper prints M12 and M13 as (2.33741 J_p/L^2 + 0.444843 m + 1.6002 M_p): the same three
//! integrals, each short of one factor L. That form is not dimensionally a coupling (kg m) and it is
//! not what the paper simulated: its own printed fast gains are reproduced only with the form
//! above (see `control::composite` tests). The FMU uses the derived form.

use super::modes::Mode;
use super::params::ArmParams;
use crate::quadrature::UnitRule;
use nalgebra::DMatrix;

/// The dimensionless integrals of the mode shapes; they depend on the eigenvalues a_j only.
#[derive(Debug, Clone)]
pub struct ModeIntegrals {
    /// int_0^1 xi phi_j
    pub xi_phi: Vec<f64>,
    /// int_0^1 phi_j phi_k
    pub phi_phi: DMatrix<f64>,
    /// int_0^1 phi_j'' phi_k''
    pub d2phi_d2phi: DMatrix<f64>,
    /// phi_j(1)
    pub phi_tip: Vec<f64>,
    /// phi_j'(1)
    pub dphi_tip: Vec<f64>,
}

impl ModeIntegrals {
    pub fn new(a: &[f64]) -> Self {
        let modes: Vec<Mode> = a.iter().map(|&a| Mode::new(a)).collect();
        let n = modes.len();
        let rule = UnitRule::beam();
        let xi_phi = modes
            .iter()
            .map(|m| rule.integrate(|x| x * m.phi(x)))
            .collect();
        let phi_phi = DMatrix::from_fn(n, n, |j, k| {
            rule.integrate(|x| modes[j].phi(x) * modes[k].phi(x))
        });
        let d2phi_d2phi = DMatrix::from_fn(n, n, |j, k| {
            rule.integrate(|x| modes[j].d2phi(x) * modes[k].d2phi(x))
        });
        ModeIntegrals {
            xi_phi,
            phi_phi,
            d2phi_d2phi,
            phi_tip: modes.iter().map(|m| m.phi(1.0)).collect(),
            dphi_tip: modes.iter().map(|m| m.dphi(1.0)).collect(),
        }
    }
}

/// The matrices of eq. (1) for one parameter set, at delta = 0.
#[derive(Debug, Clone)]
pub struct ArmMatrices {
    /// Number of modes n; generalized coordinates q = (theta, delta_1..delta_n).
    pub n: usize,
    /// Mass matrix at delta = 0, (n+1) x (n+1): [[M11, M1^T], [M1, Mee]].
    pub mass: DMatrix<f64>,
    /// The delta-dependent part of the rotary inertia and of the centrifugal force, n x n.
    pub mw: DMatrix<f64>,
    /// Stiffness, n x n, with its off-diagonal coupling.
    pub stiffness: DMatrix<f64>,
    /// phi_j(1): tip deflection w(L) = phi_tip . delta.
    pub phi_tip: Vec<f64>,
}

impl ArmMatrices {
    pub fn new(p: &ArmParams) -> Self {
        Self::from_integrals(p, &ModeIntegrals::new(&p.a))
    }

    pub fn from_integrals(p: &ArmParams, c: &ModeIntegrals) -> Self {
        let n = p.modes();
        let (l, m, mp, jp) = (p.l, p.m_beam, p.m_payload, p.j_payload);
        let mut mass = DMatrix::zeros(n + 1, n + 1);
        mass[(0, 0)] = p.j_h + jp + m * l * l / 3.0 + mp * l * l;
        for j in 0..n {
            let m1 = m * l * c.xi_phi[j] + mp * l * c.phi_tip[j] + jp * c.dphi_tip[j] / l;
            mass[(0, j + 1)] = m1;
            mass[(j + 1, 0)] = m1;
        }
        let mw = DMatrix::from_fn(n, n, |j, k| {
            m * c.phi_phi[(j, k)] + mp * c.phi_tip[j] * c.phi_tip[k]
        });
        for j in 0..n {
            for k in 0..n {
                mass[(j + 1, k + 1)] = mw[(j, k)] + jp * c.dphi_tip[j] * c.dphi_tip[k] / (l * l);
            }
        }
        let stiffness = c.d2phi_d2phi.map(|v| p.ei / l.powi(3) * v);
        ArmMatrices {
            n,
            mass,
            mw,
            stiffness,
            phi_tip: c.phi_tip.clone(),
        }
    }

    /// The elastic block of the mass matrix, Mee.
    pub fn mass_ee(&self) -> DMatrix<f64> {
        self.mass.view((1, 1), (self.n, self.n)).into_owned()
    }

    /// Diagonal of K: the spring constants k_i of eq. (5).
    pub fn spring_constants(&self) -> Vec<f64> {
        (0..self.n).map(|j| self.stiffness[(j, j)]).collect()
    }

    /// Frequencies [rad/s] of the arm with the hub clamped (theta fixed): eig(K, Mee).
    pub fn clamped_frequencies(&self, diagonal_stiffness: bool) -> Vec<f64> {
        let k = self.stiffness_used(diagonal_stiffness);
        generalized_frequencies(&k, &self.mass_ee())
    }

    /// Frequencies [rad/s] of the free-swinging arm linearized about rest: eig(blkdiag(0, K), M).
    /// The first is the rigid-body mode, zero.
    pub fn free_frequencies(&self, diagonal_stiffness: bool) -> Vec<f64> {
        let n = self.n;
        let mut k = DMatrix::zeros(n + 1, n + 1);
        k.view_mut((1, 1), (n, n))
            .copy_from(&self.stiffness_used(diagonal_stiffness));
        generalized_frequencies(&k, &self.mass)
    }

    pub fn stiffness_used(&self, diagonal: bool) -> DMatrix<f64> {
        if diagonal {
            DMatrix::from_diagonal(&self.stiffness.diagonal())
        } else {
            self.stiffness.clone()
        }
    }
}

/// sqrt of the eigenvalues of K x = w^2 M x, ascending, via the Cholesky factor of M.
pub fn generalized_frequencies(k: &DMatrix<f64>, m: &DMatrix<f64>) -> Vec<f64> {
    let chol = m
        .clone()
        .cholesky()
        .expect("a mass matrix is positive definite");
    let l_inv = chol
        .l()
        .try_inverse()
        .expect("a Cholesky factor is invertible");
    let sym = &l_inv * k * l_inv.transpose();
    let sym = (&sym + sym.transpose()) * 0.5;
    let mut w2: Vec<f64> = sym.symmetric_eigenvalues().iter().copied().collect();
    w2.sort_by(f64::total_cmp);
    w2.into_iter().map(|v| v.max(0.0).sqrt()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(got: f64, printed: f64, digits_rel: f64) -> bool {
        (got - printed).abs() <= digits_rel * printed.abs()
    }

    /// The appendix's printed coefficients, side by side with the integrals: each agrees to the
    /// digits printed, except the M_p term of (A.14), printed 2.5072 where phi_1(1)^2 = 2.5607 (the
    /// same product appears as 2.56 in (A.7)).
    #[test]
    fn integrals_match_the_printed_appendix() {
        let c = ModeIntegrals::new(&[1.42, 4.11]);
        let checks = [
            // (A.4), (A.5): the coefficients of m and M_p and J_p/L^2 (times L, see module docs).
            ("A.4 m", c.xi_phi[0], 0.444843, 5e-6),
            ("A.4 Mp", c.phi_tip[0], 1.6002, 5e-5),
            ("A.4 Jp", c.dphi_tip[0], 2.33741, 5e-6),
            ("A.5 m", c.xi_phi[1], 0.381995, 5e-6),
            ("A.5 Mp", c.phi_tip[1], -0.525115, 5e-6),
            ("A.5 Jp", c.dphi_tip[1], -6.89773, 5e-6),
            ("A.7 Jp", c.dphi_tip[0] * c.dphi_tip[0], 5.46349, 5e-6),
            ("A.7 m", c.phi_phi[(0, 0)], 0.615, 5e-4),
            ("A.7 Mp", c.phi_tip[0] * c.phi_tip[0], 2.56, 5e-3),
            ("A.8 Jp", c.dphi_tip[0] * c.dphi_tip[1], -16.1228, 5e-6),
            ("A.8 m", c.phi_phi[(0, 1)], 0.4236, 5e-4),
            ("A.8 Mp", c.phi_tip[0] * c.phi_tip[1], -0.8403, 5e-4),
            ("A.11 Jp", c.dphi_tip[1] * c.dphi_tip[1], 47.5786, 5e-6),
            ("A.11 m", c.phi_phi[(1, 1)], 0.87754, 5e-5),
            ("A.11 Mp", c.phi_tip[1] * c.phi_tip[1], 0.275745, 5e-6),
            ("A.14 m d1", c.phi_phi[(0, 0)], 0.615, 5e-4),
            ("A.14 m d2", c.phi_phi[(0, 1)], 0.42357, 1e-4), // 0.423597: the last printed digit is off by 3
            ("A.14 Mp d2", c.phi_tip[0] * c.phi_tip[1], -0.8403, 5e-4),
            ("A.15 m d2", c.phi_phi[(1, 1)], 0.8775, 5e-4),
            ("A.15 Mp d2", c.phi_tip[1] * c.phi_tip[1], 0.2757, 5e-4),
            ("A.16 k1", c.d2phi_d2phi[(0, 0)], 7.7055, 5e-5),
            ("A.16 k2", c.d2phi_d2phi[(1, 1)], 290.059, 5e-6),
        ];
        for (name, got, printed, tol) in checks {
            assert!(
                close(got, printed, tol),
                "{name}: derived {got}, printed {printed}"
            );
        }
        // The one misprint: (A.14)'s M_p delta_1 coefficient.
        let mp_d1 = c.phi_tip[0] * c.phi_tip[0];
        assert!(close(mp_d1, 2.5607, 5e-5) && !close(mp_d1, 2.5072, 1e-2));
        // K is not diagonal for these shapes, but nearly so.
        assert!(c.d2phi_d2phi[(0, 1)].abs() < 2e-3 * c.d2phi_d2phi[(0, 0)]);
    }

    #[test]
    fn printed_m12_is_the_derived_one_divided_by_l() {
        let p = ArmParams::paper();
        let mats = ArmMatrices::new(&p);
        let printed_m12 =
            2.33741 * p.j_payload / (p.l * p.l) + 0.444843 * p.m_beam + 1.6002 * p.m_payload;
        let printed_m13 =
            -6.89773 * p.j_payload / (p.l * p.l) + 0.381995 * p.m_beam - 0.525115 * p.m_payload;
        assert!(close(mats.mass[(0, 1)], printed_m12 * p.l, 2e-5));
        assert!(close(mats.mass[(0, 2)], printed_m13 * p.l, 2e-5));
    }

    #[test]
    fn m11_is_the_rigid_arm_inertia() {
        let p = ArmParams::paper();
        let mats = ArmMatrices::new(&p);
        assert!((mats.mass[(0, 0)] - (2.0 + 0.001 + 0.2 * 1.44 / 3.0 + 0.1 * 1.44)).abs() < 1e-14);
    }

    #[test]
    fn clamped_frequencies_are_the_papers() {
        // The issue quotes about 26.4 and 206.7 rad/s; (22) gives 26 rad/s for the first.
        let mats = ArmMatrices::new(&ArmParams::paper());
        let w = mats.clamped_frequencies(true);
        assert!((w[0] - 26.435).abs() < 5e-3, "{w:?}");
        assert!((w[1] - 206.656).abs() < 5e-3, "{w:?}");
    }

    #[test]
    fn free_frequencies_lie_above_the_clamped_ones_and_meet_them_for_a_heavy_hub() {
        let paper = ArmMatrices::new(&ArmParams::paper());
        let free = paper.free_frequencies(true);
        assert!(free[0].abs() < 1e-6, "the rigid-body mode: {free:?}");
        assert!(
            (free[1] - 27.949).abs() < 5e-3 && (free[2] - 206.871).abs() < 5e-3,
            "{free:?}"
        );
        let heavy = ArmMatrices::new(&ArmParams {
            j_h: 1e9,
            ..ArmParams::paper()
        });
        let (free, clamped) = (
            heavy.free_frequencies(true),
            heavy.clamped_frequencies(true),
        );
        assert!((free[1] - clamped[0]).abs() < 1e-6 && (free[2] - clamped[1]).abs() < 1e-5);
    }

    #[test]
    fn stiffness_integral_equals_a4_mass_integral_at_a_true_clamped_free_eigenvalue() {
        // At the roots of 1 + cos a cosh a the shapes are eigenfunctions: int phi''^2 = a^4 int phi^2,
        // and distinct eigenfunctions are orthogonal. An independent check of the quadrature.
        let a = [1.875_104_068_711_961, 4.694_091_132_974_175];
        let c = ModeIntegrals::new(&a);
        for j in 0..2 {
            let ratio = c.d2phi_d2phi[(j, j)] / c.phi_phi[(j, j)];
            assert!((ratio / a[j].powi(4) - 1.0).abs() < 1e-11, "{ratio}");
        }
        assert!(c.phi_phi[(0, 1)].abs() < 1e-11 && c.d2phi_d2phi[(0, 1)].abs() < 1e-9);
    }
}
