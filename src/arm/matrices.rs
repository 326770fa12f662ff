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
//! Options beyond the paper (`PhysicsOptions`):
//!
//! Geometric stiffening. The beam is inextensible, so a point at x moves inward along the axis by
//! u(x) = -1/2 int_0^x w_s^2 ds (foreshortening). Its radius x + u enters the rotary kinetic
//! energy 1/2 theta'^2 int rho (x + u)^2, whose second-order part theta'^2 (int rho x u + M_p L u(L))
//! is, after exchanging the order of integration, -1/2 theta'^2 int_0^L N(x) w_x^2 dx with the
//! axial centrifugal force per unit theta'^2, N(x) = rho (L^2 - x^2)/2 + M_p L. In the modes:
//!
//!   T += -1/2 theta'^2 delta^T Kg delta,
//!   Kg_jk = int_0^L N phi_j,x phi_k,x dx = m/2 int (1 - xi^2) phi_j' phi_k' + M_p int phi_j' phi_k'
//!
//! (phi_j,x = phi_j'/L and dx = L dxi, so the L powers cancel: Kg is in kg, like Mw). It enters
//! exactly where Mw does, with the opposite sign: the delta equations' centrifugal force becomes
//! theta'^2 (Mw - Kg) delta and the full model's rotary inertia delta^T (Mw - Kg) delta, with its
//! Coriolis term, so the full model keeps its energy integral. The remaining velocity terms of u
//! (u_t theta' w, u theta' w_t) are of third order and dropped, as the model drops all of them.
//!
//! Gravity g in the plane of motion (theta from the horizontal, upward): a beam point is at height
//! (x + u) sin theta + w cos theta, so
//!
//!   V_g = g (m L/2 + M_p L) sin theta + g cos theta G^T delta - 1/2 g sin theta delta^T Gg delta,
//!   G_j   = m int phi_j + M_p phi_j(1),
//!   Gg_jk = int_0^L (rho (L - x) + M_p) phi_j,x phi_k,x dx = (m int (1 - xi) phi_j' phi_k'
//!           + M_p int phi_j' phi_k') / L,
//!
//! the last term the foreshortening in the weight's axial force (compressive when the arm points
//! up: the column that buckles under its own weight). It is second order like Kg and comes with
//! it: with `geometric_stiffening` off V_g stops at the first-order terms.
//!
//! Damping: see `modal_damping`.
//!
//! The paper prints M12 and M13 as (2.33741 J_p/L^2 + 0.444843 m + 1.6002 M_p): the same three
//! integrals, each short of one factor L. That form is not dimensionally a coupling (kg m) and it is
//! not what the paper simulated: its own printed fast gains are reproduced only with the form
//! above (see `control::composite` tests). The FMU uses the derived form.

use super::mode_shapes::Mode;
use super::params::{ArmParams, ParamError};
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
    /// int_0^1 phi_j (the weight's load on mode j)
    pub phi_int: Vec<f64>,
    /// int_0^1 phi_j' phi_k' (the payload's share of the axial force)
    pub dphi_dphi: DMatrix<f64>,
    /// int_0^1 (1 - xi^2) phi_j' phi_k' (the beam's own centrifugal axial force)
    pub taper_dphi_dphi: DMatrix<f64>,
    /// int_0^1 (1 - xi) phi_j' phi_k' (the beam's own weight along its axis)
    pub tail_dphi_dphi: DMatrix<f64>,
}

impl ModeIntegrals {
    pub fn new(a: &[f64]) -> Self {
        let modes: Vec<Mode> = a.iter().map(|&a| Mode::new(a)).collect();
        let n = modes.len();
        let rule = UnitRule::beam();
        // Each shape and derivative tabulated once at the nodes: every integral below is a sum
        // over the same nodes in the same order of the same products, so the values are those
        // of evaluating the shapes inside each integrand, at a fraction of the sinh/cosh calls.
        let table = |f: fn(&Mode, f64) -> f64| -> Vec<Vec<f64>> {
            modes
                .iter()
                .map(|m| rule.nodes.iter().map(|&x| f(m, x)).collect())
                .collect()
        };
        let (phi, dphi, d2phi) = (table(Mode::phi), table(Mode::dphi), table(Mode::d2phi));
        let sum = |f: &dyn Fn(usize, f64) -> f64| -> f64 {
            rule.nodes
                .iter()
                .zip(&rule.weights)
                .enumerate()
                .map(|(i, (&x, &w))| w * f(i, x))
                .sum()
        };
        let xi_phi = (0..n).map(|j| sum(&|i, x| x * phi[j][i])).collect();
        let phi_phi = DMatrix::from_fn(n, n, |j, k| sum(&|i, _| phi[j][i] * phi[k][i]));
        let d2phi_d2phi = DMatrix::from_fn(n, n, |j, k| sum(&|i, _| d2phi[j][i] * d2phi[k][i]));
        let dphi_dphi = DMatrix::from_fn(n, n, |j, k| sum(&|i, _| dphi[j][i] * dphi[k][i]));
        let taper_dphi_dphi = DMatrix::from_fn(n, n, |j, k| {
            sum(&|i, x| (1.0 - x * x) * dphi[j][i] * dphi[k][i])
        });
        let tail_dphi_dphi = DMatrix::from_fn(n, n, |j, k| {
            sum(&|i, x| (1.0 - x) * dphi[j][i] * dphi[k][i])
        });
        ModeIntegrals {
            tail_dphi_dphi,
            phi_int: (0..n).map(|j| sum(&|i, _| phi[j][i])).collect(),
            dphi_dphi,
            taper_dphi_dphi,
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
    /// The geometric (centrifugal) stiffness per unit theta'^2, Kg, n x n [kg].
    pub geometric: DMatrix<f64>,
    /// Gravity's moment arm of the rigid arm per unit g: m L/2 + M_p L [kg m].
    pub gravity_theta: f64,
    /// Gravity's modal load per unit g: G_j = m int phi_j + M_p phi_j(1) [kg].
    pub gravity_delta: Vec<f64>,
    /// Gravity's geometric stiffness per unit g sin theta, Gg, n x n [kg/m].
    pub gravity_geometric: DMatrix<f64>,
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
        let geometric = DMatrix::from_fn(n, n, |j, k| {
            0.5 * m * c.taper_dphi_dphi[(j, k)] + mp * c.dphi_dphi[(j, k)]
        });
        ArmMatrices {
            n,
            mass,
            mw,
            stiffness,
            phi_tip: c.phi_tip.clone(),
            geometric,
            gravity_theta: m * l / 2.0 + mp * l,
            gravity_delta: (0..n)
                .map(|j| m * c.phi_int[j] + mp * c.phi_tip[j])
                .collect(),
            gravity_geometric: DMatrix::from_fn(n, n, |j, k| {
                (m * c.tail_dphi_dphi[(j, k)] + mp * c.dphi_dphi[(j, k)]) / l
            }),
        }
    }

    /// Whether M and its elastic block Mee factorize, as every frequency below needs: parameters
    /// inside their ranges can still underflow them (a beam of length 1e-300 m).
    pub fn check_positive_definite(&self) -> Result<(), ParamError> {
        for (name, m) in [("M", self.mass.clone()), ("Mee", self.mass_ee())] {
            if m.cholesky().is_none() {
                return Err(ParamError(format!(
                    "the mass matrix {name} is not positive definite for these parameters (their scales underflow or overflow it)"
                )));
            }
        }
        Ok(())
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

    /// The clamped modes (hub held) of the stiffness used: frequencies ascending and the
    /// mass-normalized eigenvectors of K x = w^2 Mee x as columns (Phi^T Mee Phi = I).
    pub fn clamped_modes(&self, diagonal_stiffness: bool) -> (Vec<f64>, DMatrix<f64>) {
        let (l_inv, sym) = reduced(&self.stiffness_used(diagonal_stiffness), &self.mass_ee());
        let eig = sym.symmetric_eigen();
        let mut order: Vec<usize> = (0..self.n).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let omega = order
            .iter()
            .map(|&i| eig.eigenvalues[i].max(0.0).sqrt())
            .collect();
        // x = L^-T v: then x^T Mee x = v^T v = 1.
        let phi = DMatrix::from_fn(self.n, self.n, |r, c| {
            (0..self.n)
                .map(|s| l_inv[(s, r)] * eig.eigenvectors[(s, order[c])])
                .sum()
        });
        (omega, phi)
    }

    /// The modal damping matrix C = Mee Phi diag(2 zeta_j omega_j) Phi^T Mee of the clamped modes
    /// (`clamped_modes`). The assumed modes are not orthogonal, so a diagonal damping in delta
    /// would not give each vibration mode its ratio; this C does, exactly: in the clamped modal
    /// coordinates eta = Phi^T Mee delta the hub-held equations Mee delta'' + C delta' + K delta = 0
    /// become eta_j'' + 2 zeta_j omega_j eta_j' + omega_j^2 eta_j = 0. zeta[j] goes with the j-th
    /// lowest clamped frequency. C is symmetric positive semi-definite, so it only dissipates.
    pub fn modal_damping(&self, zeta: &[f64], diagonal_stiffness: bool) -> DMatrix<f64> {
        let (omega, phi) = self.clamped_modes(diagonal_stiffness);
        let d = DMatrix::from_fn(self.n, self.n, |r, c| {
            if r == c {
                2.0 * zeta[r] * omega[r]
            } else {
                0.0
            }
        });
        let mee_phi = self.mass_ee() * phi;
        let c = &mee_phi * d * mee_phi.transpose();
        (&c + c.transpose()) * 0.5
    }

    pub fn stiffness_used(&self, diagonal: bool) -> DMatrix<f64> {
        if diagonal {
            DMatrix::from_diagonal(&self.stiffness.diagonal())
        } else {
            self.stiffness.clone()
        }
    }
}

/// K x = w^2 M x as the symmetric L^-1 K L^-T (M = L L^T): (L^-1, that matrix).
fn reduced(k: &DMatrix<f64>, m: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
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
    (l_inv, sym)
}

/// sqrt of the eigenvalues of K x = w^2 M x, ascending, via the Cholesky factor of M.
pub fn generalized_frequencies(k: &DMatrix<f64>, m: &DMatrix<f64>) -> Vec<f64> {
    let (_, sym) = reduced(k, m);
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
        // About 26.4 and 206.7 rad/s; the paper's (22) gives 26 rad/s for the first.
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

    /// Southwell's coefficient of a uniform cantilever's first mode is the Rayleigh quotient of
    /// the centrifugal axial force on the non-rotating shape: int (1 - xi^2)/2 phi'^2 / int phi^2
    /// = 1.193 (e.g. Bramwell, Helicopter Dynamics; Wright et al. 1982). An independent check of
    /// Kg's beam term and its L powers (the ratio is dimensionless only if they are right).
    #[test]
    fn geometric_stiffness_gives_southwells_coefficient() {
        let p = ArmParams {
            m_payload: 0.0,
            j_payload: 0.0,
            a: vec![1.875_104_068_711_961],
            ..ArmParams::paper()
        };
        let mats = ArmMatrices::new(&p);
        let k1 = mats.geometric[(0, 0)] / mats.mw[(0, 0)];
        assert!((k1 - 1.193).abs() < 5e-4, "K_1 = {k1}");
        // The payload's part: a constant axial force M_p L over the beam.
        let with_tip = ArmMatrices::new(&ArmParams {
            m_payload: 0.3,
            ..p.clone()
        });
        let c = ModeIntegrals::new(&p.a);
        let want = mats.geometric[(0, 0)] + 0.3 * c.dphi_dphi[(0, 0)];
        assert!((with_tip.geometric[(0, 0)] - want).abs() < 1e-14);
    }

    /// Clamped-free shape integrals in closed form: int phi = 2 / a for phi of (A.1) at a root
    /// of 1 + cos a cosh a (integrating phi_xxxx = a^4 phi with a shear-free tip gives
    /// int phi = -phi_xxx(0) / a^4 = 2 a^3 / a^4), and the gravity moment arm is the rigid arm's.
    #[test]
    fn gravity_loads_are_the_weights_moments() {
        for a in [1.875_104_068_711_961, 4.694_091_132_974_175] {
            let c = ModeIntegrals::new(&[a]);
            assert!((c.phi_int[0] - 2.0 / a).abs() < 1e-10, "{}", c.phi_int[0]);
        }
        let p = ArmParams::paper();
        let mats = ArmMatrices::new(&p);
        assert!((mats.gravity_theta - (0.2 * 0.6 + 0.1 * 1.2)).abs() < 1e-15);
        let c = ModeIntegrals::new(&p.a);
        assert!((mats.gravity_delta[1] - (0.2 * c.phi_int[1] + 0.1 * c.phi_tip[1])).abs() < 1e-15);
    }

    /// The clamped modes are mass-normalized eigenvectors and C is diagonal in them, 2 zeta omega.
    #[test]
    fn modal_damping_is_diagonal_in_the_clamped_modes() {
        let mats = ArmMatrices::new(&ArmParams {
            a: vec![1.42, 4.11, 7.2],
            ..ArmParams::paper()
        });
        for diagonal in [true, false] {
            let (omega, phi) = mats.clamped_modes(diagonal);
            let want = mats.clamped_frequencies(diagonal);
            let k = mats.stiffness_used(diagonal);
            let modal_m = phi.transpose() * mats.mass_ee() * &phi;
            let modal_k = phi.transpose() * &k * &phi;
            let zeta = [0.01, 0.2, 0.05];
            let modal_c = phi.transpose() * mats.modal_damping(&zeta, diagonal) * &phi;
            for r in 0..3 {
                assert!((omega[r] - want[r]).abs() < 1e-9 * want[r]);
                for c in 0..3 {
                    let id = if r == c { 1.0 } else { 0.0 };
                    assert!((modal_m[(r, c)] - id).abs() < 1e-12);
                    let w2 = if r == c { omega[r] * omega[r] } else { 0.0 };
                    assert!((modal_k[(r, c)] - w2).abs() < 1e-9 * omega[2] * omega[2]);
                    let cw = if r == c {
                        2.0 * zeta[r] * omega[r]
                    } else {
                        0.0
                    };
                    assert!((modal_c[(r, c)] - cw).abs() < 1e-10 * omega[2], "{r} {c}");
                }
            }
        }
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

    #[test]
    fn tabulated_integrals_equal_the_shapes_integrated_one_by_one_bit_for_bit() {
        // The integrands evaluated at each node inside the rule, as the quadrature defines them.
        let a = [1.42, 4.11, 7.5, 10.9, 14.1, 17.3, 20.4, 23.6];
        let c = ModeIntegrals::new(&a);
        let rule = UnitRule::beam();
        let m: Vec<Mode> = a.iter().map(|&a| Mode::new(a)).collect();
        for j in 0..a.len() {
            assert_eq!(
                c.xi_phi[j].to_bits(),
                rule.integrate(|x| x * m[j].phi(x)).to_bits()
            );
            assert_eq!(
                c.phi_int[j].to_bits(),
                rule.integrate(|x| m[j].phi(x)).to_bits()
            );
            for k in 0..a.len() {
                let pairs: [(f64, f64); 5] = [
                    (
                        c.phi_phi[(j, k)],
                        rule.integrate(|x| m[j].phi(x) * m[k].phi(x)),
                    ),
                    (
                        c.d2phi_d2phi[(j, k)],
                        rule.integrate(|x| m[j].d2phi(x) * m[k].d2phi(x)),
                    ),
                    (
                        c.dphi_dphi[(j, k)],
                        rule.integrate(|x| m[j].dphi(x) * m[k].dphi(x)),
                    ),
                    (
                        c.taper_dphi_dphi[(j, k)],
                        rule.integrate(|x| (1.0 - x * x) * m[j].dphi(x) * m[k].dphi(x)),
                    ),
                    (
                        c.tail_dphi_dphi[(j, k)],
                        rule.integrate(|x| (1.0 - x) * m[j].dphi(x) * m[k].dphi(x)),
                    ),
                ];
                for (got, want) in pairs {
                    assert_eq!(got.to_bits(), want.to_bits(), "mode pair {j} {k}");
                }
            }
        }
    }
}
