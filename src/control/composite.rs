//! The paper's two controllers for the one-link arm: computed torque (2) and the composite
//! slow/fast law (17)-(20) built on the singular perturbation model (3)-(16).
//!
//! The arm moves in the horizontal plane, so f1 = f2 = 0 and, at delta = 0, M and hence
//! H = M^-1 (3) do not depend on theta: every gain is a constant computed once, and the laws are
//! allocation-free functions of the measured state, fit for an FMU's doStep.
//!
//! `CompositeDesign::with_options` follows the plant's `PhysicsOptions` (see `plant_terms`):
//! gravity is compensated by the slow law and loads the quasi-steady deflection, modal damping
//! enters the boundary-layer system (19) the LQR is designed on, and geometric stiffening makes
//! the quasi-steady deflection that of the rotating beam at the measured hub rate. The LQR is
//! designed at rest (theta_dot = 0), with gravity's geometric stiffness at the target
//! (`for_plant`), so the gains stay constants; the stiffness changes along the motion reach the
//! law through the quasi-steady deflection, which is evaluated at the measured state.
//!
//! `CompositeDesign::for_plant` designs on the equations the plant integrates: the paper's
//! diagonal K or the full model's coupled K (`ModelVariant`).

use super::care::{lqr, CareError};
use super::plant_terms::{cholesky_solve, PlantTerms, QuasiSteadyError};
use crate::arm::dynamics::MAX_MODES;
use crate::arm::{ArmMatrices, ModelVariant, PhysicsOptions};
use nalgebra::{Complex, DMatrix};
use std::fmt;

/// Tuning of both laws; the paper's values are `ControlParams::paper()`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlParams {
    /// Position gain k_p of (2)/(18).
    pub k_p: f64,
    /// Velocity gain k_v of (2)/(18).
    pub k_v: f64,
    /// LQR state weight: Q = q I on (eta1, eta2).
    pub q: f64,
    /// LQR input weight R = r on T_f.
    pub r: f64,
}

impl ControlParams {
    /// Section 4: k_p = omega_n^2, k_v = 2 omega_n with omega_n = 4 rad/s (23), well below the
    /// first clamped frequency (~26 rad/s) so the rigid loop does not excite it; Q = 30 I, R = 5.
    pub fn paper() -> Self {
        ControlParams {
            k_p: 16.0,
            k_v: 8.0,
            q: 30.0,
            r: 5.0,
        }
    }
}

/// The desired joint trajectory at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    pub theta: f64,
    pub theta_dot: f64,
    pub theta_ddot: f64,
}

/// What the controller measures: hub angle and rate, modal deflections and their rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmMeasurement<'a> {
    pub theta: f64,
    pub theta_dot: f64,
    pub delta: &'a [f64],
    pub delta_dot: &'a [f64],
}

/// The controller's inputs in their FMI order, (theta_ref, theta_ref_dot, theta_ref_ddot, theta,
/// theta_dot, delta_1..n, delta_dot_1..n): the layout `CompositeDesign::torque_gradients` uses.
// Inline into the controller's torque read, which every communication step makes.
#[inline(always)]
pub fn split_inputs(x: &[f64], n: usize) -> (Reference, ArmMeasurement<'_>) {
    // One bounds check for all: the five scalars lie before the modal inputs.
    let (delta, delta_dot) = x[5..5 + 2 * n].split_at(n);
    let [theta_ref, theta_ref_dot, theta_ref_ddot, theta, theta_dot] = x[..5] else {
        unreachable!("x holds the modal inputs after five others")
    };
    let reference = Reference {
        theta: theta_ref,
        theta_dot: theta_ref_dot,
        theta_ddot: theta_ref_ddot,
    };
    let measured = ArmMeasurement {
        theta,
        theta_dot,
        delta,
        delta_dot,
    };
    (reference, measured)
}

/// Why a controller cannot be designed from these parameters.
#[derive(Debug, Clone, PartialEq)]
pub enum DesignError {
    /// An LQR weight is not finite and > 0 (q = 0 would leave the fast modes undamped, r <= 0
    /// makes the cost unbounded below).
    InvalidWeight { name: &'static str, value: f64 },
    /// k_p or k_v not finite and > 0.
    UnstableRigidLoop { k_p: f64, k_v: f64 },
    /// The arm matrices cannot be split as (3)-(7) requires.
    InvalidArm(String),
    /// The physics options do not fit the arm (names the option and its rule).
    InvalidOptions(String),
    /// The boundary-layer pair (19) admits no stabilizing LQR.
    FastNotStabilizable(CareError),
    /// The fast closed loop came out with an eigenvalue off the open left half plane.
    FastNotHurwitz { eigenvalue: Complex<f64> },
}

impl fmt::Display for DesignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DesignError::InvalidWeight { name, value } => write!(
                f,
                "LQR weight {name} = {value} must be finite and > 0 for the fast control (20) \
                 to be a well-posed regulator"
            ),
            DesignError::UnstableRigidLoop { k_p, k_v } => write!(
                f,
                "k_p = {k_p}, k_v = {k_v}: both must be finite and > 0, otherwise the rigid \
                 tracking-error dynamics s^2 + k_v s + k_p of (2)/(18) is not asymptotically stable"
            ),
            DesignError::InvalidArm(why) => write!(f, "arm model unusable for the design: {why}"),
            DesignError::InvalidOptions(why) => write!(f, "physics options unusable: {why}"),
            DesignError::FastNotStabilizable(e) => {
                write!(
                    f,
                    "the boundary-layer system (19) cannot be stabilized: {e}"
                )
            }
            DesignError::FastNotHurwitz { eigenvalue } => write!(
                f,
                "the fast closed loop (16) with (20) has the eigenvalue {eigenvalue}, not in the \
                 open left half plane"
            ),
        }
    }
}

impl std::error::Error for DesignError {}

/// The singular perturbation model of the arm at delta = 0: the pieces of (3)-(16) that the
/// composite law needs. `new` and `with_damping` take K's diagonal, as in (5)-(6) and the
/// paper's plant equations; `with_stiffness` the coupled K of the full model.
#[derive(Debug, Clone)]
pub struct SingularPerturbation {
    /// M11, the rigid-arm inertia of (11)/(13).
    pub m11: f64,
    /// H21 and H22 of (3).
    pub h21: Vec<f64>,
    pub h22: DMatrix<f64>,
    /// k_i of (5), the diagonal of K.
    pub spring_constants: Vec<f64>,
    /// The common scale k = min k_i, mu = 1/k and epsilon = sqrt(mu).
    pub k: f64,
    pub mu: f64,
    pub epsilon: f64,
    /// H22^-1 H21: the quasi-steady elastic force (9) is zeta_bar = this * T_bar.
    pub zeta_bar_gain: Vec<f64>,
    /// The boundary-layer pair (19) in the fast time tau = t / epsilon, scaled by k_tilde as
    /// (8b) implies: A = [[0, I], [-k_tilde H22, D]], B = [[0], [k_tilde H21]], with D = 0
    /// undamped and D = -k_tilde H22 C K_d^-1 / epsilon with the modal damping C (see
    /// `with_damping`).
    pub a_fast: DMatrix<f64>,
    pub b_fast: DMatrix<f64>,
}

impl SingularPerturbation {
    pub fn new(mats: &ArmMatrices) -> Result<Self, DesignError> {
        Self::with_damping(mats, None)
    }

    /// With the damping force -C delta' in r_e: zeta = K_d delta and zeta' = eta2 / epsilon turn
    /// it into -K_d H22 C K_d^-1 eta2 / epsilon in zeta'' = k d(eta2)/d(tau); dividing by k
    /// leaves -k_tilde H22 C K_d^-1 / epsilon. C ~ 2 zeta omega Mee and K_d ~ omega^2 Mee make
    /// it ~ 2 zeta (epsilon omega): the same order in epsilon as the stiffness block's fast
    /// frequency epsilon omega, so it belongs in the boundary layer, not in the slow model.
    pub fn with_damping(
        mats: &ArmMatrices,
        damping: Option<&DMatrix<f64>>,
    ) -> Result<Self, DesignError> {
        Self::with_stiffness(mats, damping, None)
    }

    /// With `coupled` = Some(K), the stiffness matrix with its off-diagonal couplings (the full
    /// model's): zeta = K delta and K_tilde = K / k replace their diagonal forms, so the
    /// boundary layer is A = [[0, I], [-K_tilde H22, D]], B = [[0], [K_tilde H21]] with
    /// D = -K_tilde H22 C K^-1 / epsilon. None is the paper's diagonal K, bit for bit.
    pub fn with_stiffness(
        mats: &ArmMatrices,
        damping: Option<&DMatrix<f64>>,
        coupled: Option<&DMatrix<f64>>,
    ) -> Result<Self, DesignError> {
        let n = mats.n;
        let bad = |why: String| Err(DesignError::InvalidArm(why));
        if n == 0 {
            return bad("there are no elastic modes to control".into());
        }
        if mats.mass.shape() != (n + 1, n + 1) || mats.stiffness.shape() != (n, n) {
            return bad(format!("matrix sizes do not match n = {n} modes"));
        }
        if mats
            .mass
            .iter()
            .chain(mats.stiffness.iter())
            .any(|v| !v.is_finite())
        {
            return bad("the mass or stiffness matrix has a NaN or infinite entry".into());
        }
        let h = match mats.mass.clone().cholesky() {
            Some(c) => c.inverse(),
            None => return bad("the mass matrix is not positive definite".into()),
        };
        let spring_constants = mats.spring_constants();
        if let Some(k) = spring_constants.iter().find(|k| k.is_nan() || **k <= 0.0) {
            return bad(format!(
                "spring constant {k} must be > 0 for the scaling (5)"
            ));
        }
        let k = spring_constants
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let h21: Vec<f64> = (0..n)
            .map(|i| 0.5 * (h[(i + 1, 0)] + h[(0, i + 1)]))
            .collect();
        let h22 = h.view((1, 1), (n, n)).into_owned();
        let h22 = (&h22 + h22.transpose()) * 0.5;
        // A principal block of the positive definite H: always factorizable.
        let Some(h22_chol) = h22.clone().cholesky() else {
            return bad("H22 is not positive definite".into());
        };
        let zeta_bar_gain = h22_chol.solve(&nalgebra::DVector::from_column_slice(&h21));
        let mut a_fast = DMatrix::zeros(2 * n, 2 * n);
        let mut b_fast = DMatrix::zeros(2 * n, 1);
        if let Some(stiffness) = coupled {
            let Some(k_chol) = stiffness.clone().cholesky() else {
                return bad("the stiffness matrix K is not positive definite".into());
            };
            let k_tilde = stiffness / k;
            let kh22 = &k_tilde * &h22;
            let kh21 = &k_tilde * nalgebra::DVector::from_column_slice(&h21);
            let d = damping.map(|c| {
                // K_tilde H22 C K^-1 = (K^-1 (K_tilde H22 C)^T)^T, K symmetric.
                let khc = &kh22 * c;
                k_chol.solve(&khc.transpose()).transpose() / (1.0 / k).sqrt()
            });
            for i in 0..n {
                a_fast[(i, n + i)] = 1.0;
                for j in 0..n {
                    a_fast[(n + i, j)] = -kh22[(i, j)];
                    if let Some(d) = &d {
                        a_fast[(n + i, n + j)] = -d[(i, j)];
                    }
                }
                b_fast[(n + i, 0)] = kh21[i];
            }
        } else {
            Self::fill_diagonal(
                &mut a_fast,
                &mut b_fast,
                &h21,
                &h22,
                &spring_constants,
                damping,
            );
        }
        Ok(SingularPerturbation {
            m11: mats.mass[(0, 0)],
            h21,
            h22,
            spring_constants,
            k,
            mu: 1.0 / k,
            epsilon: (1.0 / k).sqrt(),
            zeta_bar_gain: zeta_bar_gain.iter().copied().collect(),
            a_fast,
            b_fast,
        })
    }

    /// The boundary layer of the paper's diagonal K (`with_stiffness` without `coupled`).
    fn fill_diagonal(
        a_fast: &mut DMatrix<f64>,
        b_fast: &mut DMatrix<f64>,
        h21: &[f64],
        h22: &DMatrix<f64>,
        spring_constants: &[f64],
        damping: Option<&DMatrix<f64>>,
    ) {
        let n = h21.len();
        let k = spring_constants
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        for i in 0..n {
            let k_tilde = spring_constants[i] / k;
            a_fast[(i, n + i)] = 1.0;
            for j in 0..n {
                a_fast[(n + i, j)] = -k_tilde * h22[(i, j)];
            }
            b_fast[(n + i, 0)] = k_tilde * h21[i];
        }
        if let Some(c) = damping {
            let epsilon = (1.0 / k).sqrt();
            let h22_c = h22 * c;
            for i in 0..n {
                let k_tilde = spring_constants[i] / k;
                for j in 0..n {
                    a_fast[(n + i, n + j)] =
                        -k_tilde * h22_c[(i, j)] / (spring_constants[j] * epsilon);
                }
            }
        }
    }
}

/// Both controllers' constants, designed once per parameter set.
#[derive(Debug, Clone)]
pub struct CompositeDesign {
    pub params: ControlParams,
    pub n: usize,
    pub m11: f64,
    /// H22^-1 H21, see `SingularPerturbation::zeta_bar_gain`.
    pub zeta_bar_gain: Vec<f64>,
    pub spring_constants: Vec<f64>,
    pub epsilon: f64,
    pub mu: f64,
    /// The fast gains of (20), with the sign convention T_f = -(k_pf . eta1 + k_vf . eta2), the
    /// one under which the paper's printed values come out of the LQR.
    pub k_pf: Vec<f64>,
    pub k_vf: Vec<f64>,
    /// Eigenvalues of the fast closed loop, in the fast time scale tau = t / epsilon (divide by
    /// epsilon for rad/s).
    pub fast_eigenvalues: Vec<Complex<f64>>,
    /// The plant options the laws compensate (none for `new`).
    pub plant: PlantTerms,
    /// The equations designed on: the paper's (diagonal K) or the full model's (coupled K).
    pub variant: ModelVariant,
    /// K as the design uses it, row-major n x n: diag(k_i) for the paper's equations, the
    /// integrated K for the full model's.
    pub stiffness: Vec<f64>,
    /// K^-1 row-major (coupled K only, else empty): the quasi-steady deflection without
    /// stiffening.
    pub stiffness_inverse: Vec<f64>,
    /// S k_pf and epsilon S k_vf with the boundary layer's stiffness S (coupled only, else
    /// empty): T_f = -(S k_pf . (delta - delta_bar) + epsilon S k_vf . delta_dot), S symmetric:
    /// S = K, or K - g sin(target) Gg with stiffening and gravity (see `for_plant`).
    pub k_pf_delta: Vec<f64>,
    pub k_vf_delta: Vec<f64>,
}

impl CompositeDesign {
    /// The paper's design: horizontal plane, no damping, no stiffening.
    pub fn new(mats: &ArmMatrices, params: &ControlParams) -> Result<Self, DesignError> {
        Self::with_options(mats, params, &PhysicsOptions::default())
    }

    /// The design for a plant with these options (see the module comment); the default options
    /// give `new`'s design, bit for bit.
    pub fn with_options(
        mats: &ArmMatrices,
        params: &ControlParams,
        options: &PhysicsOptions,
    ) -> Result<Self, DesignError> {
        Self::for_plant(mats, params, options, ModelVariant::Paper, 0.0)
    }

    /// Whether `for_plant`'s design depends on its `target` (stiffening and gravity both on).
    pub fn depends_on_target(options: &PhysicsOptions) -> bool {
        options.geometric_stiffening && options.g != 0.0
    }

    /// The design on the equations the plant integrates with `variant`: the paper's equations
    /// keep K diagonal (`with_options`, bit for bit); the full model's K keeps its couplings,
    /// in the boundary layer (`SingularPerturbation::with_stiffness`), the fast variables
    /// zeta = K delta and the quasi-steady deflection. The full model's other terms
    /// (delta^T Mw delta in M11 and its Coriolis torque g1) are of second order in the
    /// deflection and vanish from the linearization the design is made on.
    ///
    /// With geometric stiffening and gravity the boundary layer is designed on the stiffness
    /// the beam has at rest at `target` (the hub angle the loop is to hold), K - g sin(target)
    /// Gg: the weight's axial force softens the beam upright and stiffens it hanging, and a
    /// fast design on the unloaded K misjudges the upright beam enough to destabilize the slow
    /// mode of a lightly separated arm (`control::closed_loop` finds it). Otherwise `target`
    /// is not used.
    pub fn for_plant(
        mats: &ArmMatrices,
        params: &ControlParams,
        options: &PhysicsOptions,
        variant: ModelVariant,
        target: f64,
    ) -> Result<Self, DesignError> {
        for (name, value) in [("q", params.q), ("r", params.r)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(DesignError::InvalidWeight { name, value });
            }
        }
        let gains_ok = |g: f64| g.is_finite() && g > 0.0;
        if !(gains_ok(params.k_p) && gains_ok(params.k_v)) {
            return Err(DesignError::UnstableRigidLoop {
                k_p: params.k_p,
                k_v: params.k_v,
            });
        }
        options
            .validate(mats.n)
            .map_err(|e| DesignError::InvalidOptions(e.0))?;
        // The paper's laws need no scratch arrays, so only the options bound n.
        let paper_laws = options.g == 0.0 && !options.geometric_stiffening;
        if mats.n > MAX_MODES && !paper_laws {
            return Err(DesignError::InvalidArm(format!(
                "{} modes exceed the supported {MAX_MODES}",
                mats.n
            )));
        }
        let diagonal = variant == ModelVariant::Paper;
        let damping = options
            .damped()
            .then(|| mats.modal_damping(&options.zeta, diagonal));
        let g_sin = options.g * target.sin();
        let loaded = Self::depends_on_target(options) && g_sin != 0.0;
        if !target.is_finite() {
            return Err(DesignError::InvalidOptions(format!(
                "the target hub angle theta_ref = {target} must be finite"
            )));
        }
        let coupled = (!diagonal || loaded)
            .then(|| mats.stiffness_used(diagonal) - &mats.gravity_geometric * g_sin);
        if let Some(k) = &coupled {
            if loaded && k.clone().cholesky().is_none() {
                return Err(DesignError::InvalidOptions(format!(
                    "with geometric_stiffening and g = {} the beam at rest at theta_ref = \
                     {target} rad has the stiffness K - g sin(theta_ref) Gg, which is not \
                     positive definite: the beam buckles under its own weight there and no \
                     boundary-layer design (19) exists",
                    options.g
                )));
            }
        }
        let sp = SingularPerturbation::with_stiffness(mats, damping.as_ref(), coupled.as_ref())?;
        let n = mats.n;
        let q = DMatrix::identity(2 * n, 2 * n) * params.q;
        let r = DMatrix::from_element(1, 1, params.r);
        let design =
            lqr(&sp.a_fast, &sp.b_fast, &q, &r).map_err(DesignError::FastNotStabilizable)?;
        if let Some(&eigenvalue) = design
            .closed_loop_eigenvalues
            .iter()
            .find(|l| l.re.is_nan() || l.re >= 0.0)
        {
            return Err(DesignError::FastNotHurwitz { eigenvalue });
        }
        let k_pf: Vec<f64> = (0..n).map(|i| design.gain[(0, i)]).collect();
        let k_vf: Vec<f64> = (0..n).map(|i| design.gain[(0, n + i)]).collect();
        let stiffness = mats.stiffness_used(diagonal);
        let row_major = |m: &DMatrix<f64>| m.transpose().as_slice().to_vec();
        let (stiffness_inverse, k_pf_delta, k_vf_delta) = match &coupled {
            None => (Vec::new(), Vec::new(), Vec::new()),
            Some(k) => {
                let Some(inverse) = stiffness.clone().cholesky().map(|c| c.inverse()) else {
                    return Err(DesignError::InvalidArm(
                        "the stiffness matrix K is not positive definite".into(),
                    ));
                };
                let kp = k * nalgebra::DVector::from_column_slice(&k_pf);
                let kv = k * nalgebra::DVector::from_column_slice(&k_vf) * sp.epsilon;
                (
                    row_major(&inverse),
                    kp.iter().copied().collect(),
                    kv.iter().copied().collect(),
                )
            }
        };
        Ok(CompositeDesign {
            params: *params,
            n,
            m11: sp.m11,
            zeta_bar_gain: sp.zeta_bar_gain,
            spring_constants: sp.spring_constants,
            epsilon: sp.epsilon,
            mu: sp.mu,
            k_pf,
            k_vf,
            fast_eigenvalues: design.closed_loop_eigenvalues,
            plant: PlantTerms::with_stiffness(mats, options, &stiffness),
            variant,
            stiffness: row_major(&stiffness),
            stiffness_inverse,
            k_pf_delta,
            k_vf_delta,
        })
    }

    /// Computed torque (2), which is also the slow control (18): with f1 = 0 and delta_s = 0 it
    /// makes the rigid model (13) follow the reference with error dynamics s^2 + k_v s + k_p.
    /// With gravity it adds the hub's gravity torque grav0 at the measured state (the weight's
    /// f1), so the rigid loop keeps those error dynamics and holds any angle without offset.
    pub fn computed_torque(&self, reference: Reference, state: &ArmMeasurement) -> f64 {
        let p = &self.params;
        let t = self.m11
            * (reference.theta_ddot
                + p.k_v * (reference.theta_dot - state.theta_dot)
                + p.k_p * (reference.theta - state.theta));
        if self.plant.g == 0.0 {
            return t;
        }
        t + self.plant.gravity_torque(state.theta, state.delta)
    }

    /// The composite law (17): T = T_bar + T_f, with T_f of (20) acting on the deviation of the
    /// elastic forces from their quasi-steady value (15). Panics if `delta` or `delta_dot` does
    /// not have `n` entries; fails only as `fast_torque` does.
    pub fn composite(
        &self,
        reference: Reference,
        state: &ArmMeasurement,
    ) -> Result<f64, QuasiSteadyError> {
        let t_bar = self.computed_torque(reference, state);
        Ok(t_bar + self.fast_torque(t_bar, state)?)
    }

    /// T_f = -(k_pf . eta1 + k_vf . eta2) with zeta = diag(k_i) delta (6),
    /// eta1 = zeta - zeta_bar(T_bar) and eta2 = epsilon d(zeta)/dt (12), (15). Exposed apart from
    /// `composite` so a controller can report the slow and fast parts. Panics on a `delta` or
    /// `delta_dot` of the wrong length: that is a wiring error, not a runtime condition. Fails
    /// only with geometric stiffening, when the hub turns too fast for a quasi-steady
    /// deflection to exist (the error names the rule and the state).
    // Inline into the controller's torque read, which every communication step makes; the
    // coupled and option laws stay out of line.
    #[inline(always)]
    pub fn fast_torque(&self, t_bar: f64, state: &ArmMeasurement) -> Result<f64, QuasiSteadyError> {
        assert_eq!(
            state.delta.len(),
            self.n,
            "delta must have one entry per mode"
        );
        assert_eq!(
            state.delta_dot.len(),
            self.n,
            "delta_dot must have one entry per mode"
        );
        if self.is_coupled() || !self.plant.is_paper() {
            return self.fast_torque_with_terms(t_bar, state);
        }
        let n = self.n;
        let (k, zeta_bar_gain) = (&self.spring_constants[..n], &self.zeta_bar_gain[..n]);
        let (k_pf, k_vf) = (&self.k_pf[..n], &self.k_vf[..n]);
        let mut acc = 0.0;
        for i in 0..n {
            let k_i = k[i];
            let eta1 = k_i * state.delta[i] - zeta_bar_gain[i] * t_bar;
            let eta2 = self.epsilon * k_i * state.delta_dot[i];
            acc += k_pf[i] * eta1 + k_vf[i] * eta2;
        }
        Ok(-acc)
    }

    /// `fast_torque` past the paper's law: the coupled K, the option terms, or both.
    #[inline(never)]
    fn fast_torque_with_terms(
        &self,
        t_bar: f64,
        state: &ArmMeasurement,
    ) -> Result<f64, QuasiSteadyError> {
        if self.is_coupled() {
            return self.fast_torque_coupled(t_bar, state);
        }
        let mut acc = 0.0;
        let mut delta_bar = [0.0; MAX_MODES];
        self.quasi_steady_deflection(t_bar, state, &mut delta_bar)?;
        for i in 0..self.n {
            let k_i = self.spring_constants[i];
            let eta1 = k_i * (state.delta[i] - delta_bar[i]);
            let eta2 = self.epsilon * k_i * state.delta_dot[i];
            acc += self.k_pf[i] * eta1 + self.k_vf[i] * eta2;
        }
        Ok(-acc)
    }

    /// Whether K keeps its couplings (the full model's design).
    pub fn is_coupled(&self) -> bool {
        !self.k_pf_delta.is_empty()
    }

    /// `fast_torque` with the coupled K: eta1 = K (delta - delta_bar), eta2 = epsilon K
    /// delta_dot.
    fn fast_torque_coupled(
        &self,
        t_bar: f64,
        state: &ArmMeasurement,
    ) -> Result<f64, QuasiSteadyError> {
        let n = self.n;
        let mut acc = 0.0;
        if self.plant.is_paper() {
            // K delta_bar = H22^-1 H21 T_bar: k_pf . K delta_bar = (k_pf . zeta_bar_gain) T_bar.
            for i in 0..n {
                acc += self.k_pf_delta[i] * state.delta[i]
                    + self.k_vf_delta[i] * state.delta_dot[i]
                    - self.k_pf[i] * self.zeta_bar_gain[i] * t_bar;
            }
            return Ok(-acc);
        }
        let mut delta_bar = [0.0; MAX_MODES];
        self.quasi_steady_deflection(t_bar, state, &mut delta_bar)?;
        for i in 0..n {
            acc += self.k_pf_delta[i] * (state.delta[i] - delta_bar[i])
                + self.k_vf_delta[i] * state.delta_dot[i];
        }
        Ok(-acc)
    }

    /// The quasi-steady deflection delta_bar (9) that the slow torque `t_bar` holds the beam at,
    /// at the measured hub state; written into `out` (n entries) so the caller can report it.
    /// Without options diag(k_i)^-1 H22^-1 H21 T_bar; otherwise the solution of
    /// K_eff delta_bar = H22^-1 H21 (T_bar - grav0) - g cos theta G (`plant_terms`), K_eff = K_d
    /// without geometric stiffening (the paper's law: theta_dot^2 terms neglected).
    pub fn quasi_steady_deflection(
        &self,
        t_bar: f64,
        state: &ArmMeasurement,
        out: &mut [f64],
    ) -> Result<(), QuasiSteadyError> {
        let mut l = [0.0; MAX_MODES * MAX_MODES];
        self.quasi_steady_factored(t_bar, state, out, &mut l)
    }

    /// `quasi_steady_deflection`, leaving K_eff's Cholesky factor in `l` (with stiffening) for
    /// the gradient's adjoint solve.
    pub(crate) fn quasi_steady_factored(
        &self,
        t_bar: f64,
        state: &ArmMeasurement,
        out: &mut [f64],
        l: &mut [f64; MAX_MODES * MAX_MODES],
    ) -> Result<(), QuasiSteadyError> {
        let n = self.n;
        let out = &mut out[..n];
        let plant = &self.plant;
        let (r0, g_cos) = if plant.g == 0.0 {
            (t_bar, 0.0)
        } else {
            let r0 = t_bar - plant.gravity_torque(state.theta, state.delta);
            (r0, plant.g * state.theta.cos())
        };
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.zeta_bar_gain[i] * r0 - g_cos * plant.gravity_delta[i];
        }
        if plant.stiffening {
            plant.factor_k_eff(&self.stiffness, state.theta, state.theta_dot, l)?;
            cholesky_solve(n, l, out);
        } else if self.is_coupled() {
            let mut rhs = [0.0; MAX_MODES];
            rhs[..n].copy_from_slice(out);
            for (i, o) in out.iter_mut().enumerate() {
                *o = dot(&self.stiffness_inverse[i * n..(i + 1) * n], &rhs[..n]);
            }
        } else {
            for (o, k) in out.iter_mut().zip(&self.spring_constants) {
                *o /= k;
            }
        }
        Ok(())
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests;
