//! The continuous-time closed loop of a design and the plant it is meant for, linearized about
//! the target equilibrium: the plant's exact Jacobian (`ArmDynamics::jacobian`) closed with the
//! law's exact gradient (`CompositeDesign::torque_gradients`),
//!
//!   A_cl = A + B dT/dy,
//!
//! at the state y* where the loop holds the arm still with the reference theta_ref held
//! (velocities zero, every acceleration zero: found by Newton on the loop's own equations, so a
//! design that settles off the target is linearized where it settles). The design can give a
//! stable loop at the target only if every eigenvalue of A_cl has a negative real part, up to
//! the round-off of an undamped mode (the computed-torque law leaves the elastic modes of an
//! undamped arm on the imaginary axis: they ring, they do not grow).
//!
//! Allocates; run once per design, never on a step.

use super::composite::{split_inputs, CompositeDesign};
use super::eig::eigenvalues;
use super::plant_terms::QuasiSteadyError;
use crate::arm::ArmDynamics;
use crate::integrator::OdeSystem;
use nalgebra::{Complex, DMatrix, DVector};
use std::fmt;

/// A real part within this share of the largest pole's magnitude counts as on the imaginary
/// axis: the eigenvalue routine's round-off on A_cl, whose entries span omega_max^2.
pub const MARGINAL_SHARE: f64 = 1e-9;

/// The linearized loop at its equilibrium.
#[derive(Debug, Clone)]
pub struct LinearLoop {
    /// The equilibrium state y* = (theta, delta, 0, 0) and the torque there.
    pub equilibrium: Vec<f64>,
    pub torque: f64,
    /// A_cl, state order (theta, delta, theta_dot, delta_dot).
    pub a: DMatrix<f64>,
    /// Its eigenvalues [rad/s].
    pub poles: Vec<Complex<f64>>,
}

impl LinearLoop {
    /// The pole with the largest real part.
    pub fn rightmost(&self) -> Complex<f64> {
        *self
            .poles
            .iter()
            .max_by(|a, b| a.re.total_cmp(&b.re))
            .expect("a loop has poles")
    }

    /// The largest pole magnitude.
    pub fn fastest(&self) -> f64 {
        self.poles.iter().map(|p| p.norm()).fold(0.0, f64::max)
    }

    /// Whether no pole lies right of the imaginary axis (beyond round-off).
    pub fn is_stable(&self) -> bool {
        self.rightmost().re <= MARGINAL_SHARE * self.fastest()
    }
}

/// Why the loop cannot be linearized, or is unstable, at the target.
#[derive(Debug, Clone, PartialEq)]
pub enum LoopError {
    /// The law has no torque at a state the equilibrium search reached.
    NoTorque(QuasiSteadyError),
    /// Newton on the loop's equations found no state where it holds still.
    NoEquilibrium { theta_ref: f64, residual: f64 },
    /// The eigenvalue iteration failed on A_cl (non-finite entries).
    NoEigenvalues,
    /// A pole in the right half plane.
    Unstable {
        theta_ref: f64,
        theta: f64,
        pole: Complex<f64>,
        unstable: usize,
        fastest: f64,
    },
}

impl fmt::Display for LoopError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LoopError::NoTorque(e) => write!(f, "at the target equilibrium: {e}"),
            LoopError::NoEquilibrium {
                theta_ref,
                residual,
            } => write!(
                f,
                "the closed loop has no equilibrium near theta_ref = {theta_ref:.6} rad (Newton on \
                 its equations left an acceleration residual of {residual:.3e}): the design \
                 cannot hold the arm at the target"
            ),
            LoopError::NoEigenvalues => write!(
                f,
                "the linearized closed loop has non-finite entries: no stability verdict"
            ),
            LoopError::Unstable {
                theta_ref,
                theta,
                pole,
                unstable,
                fastest,
            } => write!(
                f,
                "the closed loop linearized about the target (theta_ref = {theta_ref:.6} rad, held \
                 at theta = {theta:.6} rad) has {unstable} eigenvalue(s) in the right half plane, \
                 the rightmost {:.4} {} {:.4}j rad/s (fastest pole {fastest:.4} rad/s): this \
                 design on these equations cannot give a stable loop at the target, a deviation \
                 from it grows until it runs away or the nonlinear terms bound it in a swing",
                pole.re,
                if pole.im < 0.0 { '-' } else { '+' },
                pole.im.abs()
            ),
        }
    }
}

impl std::error::Error for LoopError {}

/// The controller's inputs for the plant state `y` and the held reference.
fn inputs(y: &[f64], n: usize, theta_ref: f64) -> Vec<f64> {
    let mut x = vec![theta_ref, 0.0, 0.0, y[0], y[n + 1]];
    x.extend_from_slice(&y[1..=n]);
    x.extend_from_slice(&y[n + 2..]);
    x
}

/// The torque of the law at `y` and its gradient in the plant's state order.
fn law(
    design: &CompositeDesign,
    composite: bool,
    y: &[f64],
    theta_ref: f64,
) -> Result<(f64, DVector<f64>), QuasiSteadyError> {
    let n = design.n;
    let x = inputs(y, n, theta_ref);
    let (reference, state) = split_inputs(&x, n);
    let slow = design.computed_torque(reference, &state);
    let torque = match composite {
        true => slow + design.fast_torque(slow, &state)?,
        false => slow,
    };
    let len = design.input_len();
    let (mut gs, mut gf) = (vec![0.0; len], vec![0.0; len]);
    let fast = design.torque_gradients(&x, &mut gs, &mut gf);
    if composite {
        fast?;
    }
    let g = |i: usize| gs[i] + if composite { gf[i] } else { 0.0 };
    let mut dt = DVector::zeros(2 * (n + 1));
    dt[0] = g(3);
    dt[n + 1] = g(4);
    for i in 0..n {
        dt[1 + i] = g(5 + i);
        dt[n + 2 + i] = g(5 + n + i);
    }
    Ok((torque, dt))
}

/// (rhs, A_cl) of the loop at `y`.
fn evaluate(
    design: &CompositeDesign,
    composite: bool,
    plant: &ArmDynamics,
    y: &[f64],
    theta_ref: f64,
) -> Result<(f64, Vec<f64>, DMatrix<f64>), QuasiSteadyError> {
    let (torque, dt) = law(design, composite, y, theta_ref)?;
    let mut p = plant.clone();
    p.torque = torque;
    let mut dy = vec![0.0; y.len()];
    p.rhs(y, &mut dy);
    let (a, b) = p.jacobian(y);
    Ok((torque, dy, a + b * dt.transpose()))
}

/// The loop of `design` (the composite law, or computed torque) and `plant`, linearized about
/// the equilibrium that holds `theta_ref`, with its poles.
pub fn linearize(
    design: &CompositeDesign,
    composite: bool,
    plant: &ArmDynamics,
    theta_ref: f64,
) -> Result<LinearLoop, LoopError> {
    let n = design.n;
    assert_eq!(
        plant.n, n,
        "the design and the plant must have the same modes"
    );
    let m = n + 1;
    let mut y = vec![0.0; 2 * m];
    y[0] = theta_ref;
    let scale = |y: &[f64]| y[..m].iter().map(|v| v * v).sum::<f64>().sqrt().max(1.0);
    let mut converged = false;
    for _ in 0..40 {
        let (_, dy, a) =
            evaluate(design, composite, plant, &y, theta_ref).map_err(LoopError::NoTorque)?;
        // The accelerations in the positions: the lower-left block of A_cl.
        let jac = a.view((m, 0), (m, m)).into_owned();
        let r = DVector::from_column_slice(&dy[m..]);
        let Some(step) = jac.lu().solve(&r) else {
            break;
        };
        if !step.iter().all(|v| v.is_finite()) {
            break;
        }
        for (yi, s) in y[..m].iter_mut().zip(step.iter()) {
            *yi -= s;
        }
        if step.norm() <= 1e-14 * scale(&y) {
            converged = true;
            break;
        }
    }
    let (torque, dy, a) =
        evaluate(design, composite, plant, &y, theta_ref).map_err(LoopError::NoTorque)?;
    let residual = dy.iter().map(|v| v * v).sum::<f64>().sqrt();
    let acceleration_scale = a.iter().map(|v| v.abs()).fold(0.0, f64::max) * scale(&y);
    let settled = residual <= 1e-9 * acceleration_scale;
    if !converged && !settled {
        return Err(LoopError::NoEquilibrium {
            theta_ref,
            residual,
        });
    }
    let poles = eigenvalues(&a).ok_or(LoopError::NoEigenvalues)?;
    Ok(LinearLoop {
        equilibrium: y,
        torque,
        a,
        poles,
    })
}

/// `linearize`, refusing a loop with a pole right of the imaginary axis.
pub fn check(
    design: &CompositeDesign,
    composite: bool,
    plant: &ArmDynamics,
    theta_ref: f64,
) -> Result<LinearLoop, LoopError> {
    let lin = linearize(design, composite, plant, theta_ref)?;
    if lin.is_stable() {
        return Ok(lin);
    }
    let tol = MARGINAL_SHARE * lin.fastest();
    Err(LoopError::Unstable {
        theta_ref,
        theta: lin.equilibrium[0],
        pole: lin.rightmost(),
        unstable: lin.poles.iter().filter(|p| p.re > tol).count(),
        fastest: lin.fastest(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::{ArmMatrices, ArmParams, ModelVariant, PhysicsOptions};
    use crate::control::composite::ControlParams;

    fn stiff_arm() -> ArmParams {
        ArmParams {
            ei: 1e7,
            ..ArmParams::paper()
        }
    }

    /// A nearly rigid beam under computed torque: the loop's slow poles are the rigid error
    /// dynamics s^2 + k_v s + k_p = (s + 4)^2 (a double root, so perturbed by the square root of
    /// the beam's compliance), the elastic ones far out.
    #[test]
    fn a_rigid_arm_has_the_rigid_error_dynamics() {
        let p = stiff_arm();
        let options = PhysicsOptions::default();
        for variant in [ModelVariant::Paper, ModelVariant::Full] {
            let d = CompositeDesign::for_plant(
                &ArmMatrices::new(&p),
                &ControlParams::paper(),
                &options,
                variant,
                0.0,
            )
            .unwrap();
            let plant = ArmDynamics::with_options(&p, variant, &options).unwrap();
            for composite in [false, true] {
                let lin = linearize(&d, composite, &plant, 0.7).unwrap();
                let slow: Vec<_> = lin.poles.iter().filter(|l| l.norm() < 100.0).collect();
                assert_eq!(slow.len(), 2, "{:?}", lin.poles);
                // The sum and product of a pair, unlike a double root, move linearly.
                let (sum, product) = (slow[0] + slow[1], slow[0] * slow[1]);
                assert!(
                    (sum.re + 8.0).abs() < 1e-2 && sum.im.abs() < 1e-9,
                    "{slow:?}"
                );
                assert!(
                    (product.re - 16.0).abs() < 2e-2 && product.im.abs() < 1e-9,
                    "{slow:?}"
                );
                assert!(lin.is_stable());
                assert_eq!(lin.equilibrium[0], 0.7);
            }
        }
    }

    /// With gravity the loop holds the target at the plant's static sag: every acceleration of
    /// the plant's own equations vanishes there under the law's torque.
    #[test]
    fn the_equilibrium_holds_the_target_against_gravity() {
        let p = ArmParams::paper();
        let options = PhysicsOptions {
            g: 9.81,
            geometric_stiffening: true,
            zeta: vec![0.02, 0.02],
        };
        let mats = ArmMatrices::new(&p);
        let gains = ControlParams::paper();
        let d =
            CompositeDesign::for_plant(&mats, &gains, &options, ModelVariant::Full, 1.0).unwrap();
        let plant = ArmDynamics::with_options(&p, ModelVariant::Full, &options).unwrap();
        let lin = check(&d, true, &plant, 1.0).unwrap();
        let y = &lin.equilibrium;
        assert!((y[0] - 1.0).abs() < 1e-12, "{y:?}");
        assert!(y[1].abs() > 1e-4, "the beam sags: {y:?}");
        let mut p2 = plant.clone();
        p2.torque = lin.torque;
        let mut dy = vec![0.0; y.len()];
        p2.rhs(y, &mut dy);
        assert!(dy.iter().all(|v| v.abs() < 1e-9), "{dy:?}");
    }
}
