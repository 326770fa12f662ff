//! The FlexibleArm FMU's model: maps value references onto the arm's parameters and outputs,
//! and exposes the equations of motion (`arm::dynamics`) and their exact Jacobian
//! (`arm::jacobian`) to the FMI layer, which owns the state and integrates it.

use super::clamped_hub::ClampedHub;
use super::options::Options;
use crate::arm::jacobian::ArmOutput;
use crate::arm::{ArmDynamics, ArmParams, ModelVariant};
use crate::block::{Block, Breaches, Rejection, Severity, ValidityRule};
use crate::byte_codec::{ReadError, Reader, Writer};
use crate::interface::flexible_arm::vr;
use crate::interface::{indexed, BaseType, Interface};

#[derive(Debug, Clone)]
pub struct FlexibleArm {
    /// This FMU's description: which of the variants (1 to 8 modes, or the two-mode default).
    interface: &'static Interface,
    params: ArmParams,
    /// `model`, geometric stiffening, modal damping, gravity, `mode_shapes` (shared with the
    /// controller), `hub_clamped` and `tip_deflection_limit`.
    options: Options,
    theta_start: f64,
    theta_dot_start: f64,
    delta_start: Vec<f64>,
    delta_dot_start: Vec<f64>,
    torque: f64,
    /// The equations for the present parameters, built by `prepare` (dropped when one changes).
    dynamics: Option<ArmDynamics>,
    /// With `hub_clamped`: the equations of the beam on its clamped root, built beside them.
    clamp: Option<ClampedHub>,
    /// What `prepare` found beside them: (the a_j in use, omega_clamped, omega_free).
    frequencies: Option<(Vec<f64>, Vec<f64>, Vec<f64>)>,
    /// The energy the paper's equations have created since initialization, and the last
    /// (time, spurious power) it was sampled at (see `breaches`).
    spurious_work: f64,
    spurious_sample: Option<(f64, f64)>,
    /// The largest kinetic plus elastic energy since initialization, the scale of that record.
    energy_max: f64,
    initialized: bool,
}

impl FlexibleArm {
    /// The model before start values; `block::with_start_values` gives the FMU's defaults.
    pub fn blank(interface: &'static Interface) -> Self {
        let n = interface.modes;
        FlexibleArm {
            interface,
            params: ArmParams {
                a: vec![0.0; n],
                ..ArmParams::paper()
            },
            options: Options::new(n),
            theta_start: 0.0,
            theta_dot_start: 0.0,
            delta_start: vec![0.0; n],
            delta_dot_start: vec![0.0; n],
            torque: 0.0,
            dynamics: None,
            clamp: None,
            frequencies: None,
            spurious_work: 0.0,
            spurious_sample: None,
            energy_max: 0.0,
            initialized: false,
        }
    }

    pub fn create(interface: &'static Interface) -> Box<dyn Block> {
        crate::block::with_start_values(Box::new(Self::blank(interface)))
    }

    /// The number of assumed modes.
    fn n(&self) -> usize {
        self.interface.modes
    }

    fn dynamics(&self) -> &ArmDynamics {
        self.dynamics
            .as_ref()
            .expect("the FMI layer prepares the model before evaluating it")
    }

    /// `breaches` with the hard rules `hard` the state breaks already found.
    #[inline]
    fn breaches_given(&mut self, t: f64, x: &[f64], hard: Breaches) -> Breaches {
        // Every accepted step records it: the two-mode arm gets its copy with the sizes known
        // (the same operations in the same order).
        match self.n() {
            2 => self.breaches_given_n(2, t, x, hard),
            n => self.breaches_given_n(n, t, x, hard),
        }
    }

    /// `breaches_given` with `n` = `self.n()` given.
    #[inline(always)]
    fn breaches_given_n(&mut self, n: usize, t: f64, x: &[f64], hard: Breaches) -> Breaches {
        let (Some(d), Some((_, clamped, _))) = (self.dynamics.as_ref(), self.frequencies.as_ref())
        else {
            return hard;
        };
        // The paper's equations drop g1 and the delta-dependence of M: they create energy at the
        // rate theta_dot^2 delta_dot' Mw delta (trapezoidal over the accepted points), which
        // averages out with a heavy hub and runs away without one. Against the most the arm
        // has held: a controller that brings it to rest takes its energy, not the created
        // energy, away. The full model creates none: nothing to record.
        let paper = self.options.model == ModelVariant::Paper;
        if paper && hard.is_empty() {
            let power = d.spurious_power_n(n, x);
            if let Some((t0, p0)) = self.spurious_sample {
                self.spurious_work += 0.5 * (p0 + power) * (t - t0);
            }
            self.spurious_sample = Some((t, power));
            let (energy, gravity) = d.energy_and_gravity_n(n, x);
            let energy = (energy - gravity).abs();
            self.energy_max = self.energy_max.max(energy);
        }
        let w = d.tip_deflection_n(n, x).abs();
        let spin = x[n + 1].abs();
        let unstiffened = !self.options.physics.geometric_stiffening;
        hard.with(SMALL_DEFLECTION, w > SMALL_DEFLECTION_SHARE * self.params.l)
            .with(
                HUB_SPEED,
                unstiffened && spin > HUB_SPEED_SHARE * clamped[0],
            )
            .with(
                CREATED_ENERGY,
                paper && self.spurious_work.abs() > SPURIOUS_SHARE * self.energy_max,
            )
    }

    /// `hard_breaches` with `n` = `self.n()` given.
    #[inline(always)]
    fn hard_breaches_n(&self, n: usize, x: &[f64]) -> Breaches {
        let finite = x.iter().fold(true, |all, v| all & v.is_finite());
        let limit = self.options.tip_deflection_limit * self.params.l;
        let beyond = self
            .dynamics
            .as_ref()
            .is_some_and(|d| d.tip_deflection_n(n, x).abs() > limit);
        Breaches::NONE
            .with(FINITE_STATE, !finite)
            .with(TIP_DEFLECTION_LIMIT, beyond)
    }

    /// `check_real` past its hot path: a torque that is not finite, the parameters.
    #[cold]
    #[inline(never)]
    fn check_real_rest(&self, vr: u32, value: f64) -> Result<(), Rejection> {
        if vr == vr::TORQUE {
            return Err(Rejection::Discard(format!(
                "input torque = {value} must be finite; kept {}",
                self.torque
            )));
        }
        let name = self
            .interface
            .find(BaseType::Real, vr)
            .map_or("?", |v| v.name);
        let free = name.starts_with("delta_start[") || name.starts_with("delta_dot_start[");
        if let Some(rule) = Options::check_real(self.interface, vr, value) {
            return rule;
        }
        match vr {
            _ if (free || matches!(vr, vr::THETA_START | vr::THETA_DOT_START))
                && value.is_finite() =>
            {
                Ok(())
            }
            _ if free || matches!(vr, vr::THETA_START | vr::THETA_DOT_START) => Err(
                Rejection::Error(format!("parameter {name} = {value} must be finite")),
            ),
            _ => ArmParams::check_named(name, value).map_err(|e| Rejection::Error(e.0)),
        }
    }

    fn parameter(&mut self, vr: u32) -> Option<&mut f64> {
        let name = self.interface.find(BaseType::Real, vr)?.name;
        if Options::declares_real(self.interface, vr) {
            return self.options.real_mut(self.interface, vr);
        }
        match vr {
            vr::THETA_START => Some(&mut self.theta_start),
            vr::THETA_DOT_START => Some(&mut self.theta_dot_start),
            _ => match indexed(name) {
                Some(("delta_start", j)) => self.delta_start.get_mut(j),
                Some(("delta_dot_start", j)) => self.delta_dot_start.get_mut(j),
                _ => self.params.named_mut(name),
            },
        }
    }

    /// A calculated parameter: (0 = mode_eigenvalue, 1 = omega_clamped, 2 = omega_free, mode).
    fn calculated(&self, vr: u32) -> Option<(usize, usize)> {
        let (head, j) = indexed(self.interface.find(BaseType::Real, vr)?.name)?;
        let table = ["mode_eigenvalue", "omega_clamped", "omega_free"]
            .iter()
            .position(|h| *h == head)?;
        Some((table, j))
    }

    fn output(&self, vr: u32) -> Option<ArmOutput> {
        Some(match vr {
            vr::TIP_X => ArmOutput::TipX,
            vr::TIP_Y => ArmOutput::TipY,
            vr::TIP_DEFLECTION => ArmOutput::TipDeflection,
            vr::ENERGY => ArmOutput::Energy,
            vr::ANGULAR_MOMENTUM => ArmOutput::AngularMomentum,
            _ => return None,
        })
    }
}

/// The paper's equations are reported outside their validity once the energy they have created
/// exceeds this share of the arm's kinetic and elastic energy.
const SPURIOUS_SHARE: f64 = 0.01;
/// The small-deflection range the assumed-modes model is derived for: |w(L)| up to this share of L.
const SMALL_DEFLECTION_SHARE: f64 = 0.1;
/// The unstiffened beam is reported from this share of its first clamped frequency on.
const HUB_SPEED_SHARE: f64 = 0.8;

/// The rules of `RULES`, by index.
const SMALL_DEFLECTION: usize = 0;
const HUB_SPEED: usize = 1;
const CREATED_ENERGY: usize = 2;
const TIP_DEFLECTION_LIMIT: usize = 3;
const FINITE_STATE: usize = 4;

/// The plant's validity rules: soft where the equations only lose accuracy, hard where they lose
/// their meaning (docs/FlexibleArm.html, "Validity").
static RULES: [ValidityRule; 5] = [
    ValidityRule {
        name: "small_deflection",
        severity: Severity::Soft,
    },
    ValidityRule {
        name: "hub_speed",
        severity: Severity::Soft,
    },
    ValidityRule {
        name: "created_energy",
        severity: Severity::Soft,
    },
    ValidityRule {
        name: "tip_deflection_limit",
        severity: Severity::Hard,
    },
    ValidityRule {
        name: "finite_state",
        severity: Severity::Hard,
    },
];

/// The longest state vector (8 modes), for evaluations on the stack.
const STATES_MAX: usize = 2 * (8 + 1);

impl Block for FlexibleArm {
    fn interface(&self) -> &'static Interface {
        self.interface
    }

    fn get_real(&mut self, vr: u32, x: &[f64]) -> Option<f64> {
        if vr == vr::TORQUE {
            return Some(self.torque);
        }
        if vr == vr::HUB_REACTION_TORQUE {
            self.prepare().ok()?;
            return Some(self.clamp.as_ref().map_or(0.0, |c| {
                let mut dx = [0.0; STATES_MAX];
                let dx = &mut dx[..x.len()];
                c.derivatives(x, dx);
                c.reaction(x, dx, self.torque)
            }));
        }
        if let (vr::TIP_ACCELERATION, Some(c)) = (vr, self.prepare().ok().and(self.clamp.as_ref()))
        {
            let mut dx = [0.0; STATES_MAX];
            let dx = &mut dx[..x.len()];
            c.derivatives(x, dx);
            return Some(self.dynamics().tip_acceleration(x, dx));
        }
        if matches!(vr, vr::TIP_VELOCITY | vr::TIP_ACCELERATION) {
            self.prepare().ok()?;
            let d = self.dynamics();
            return Some(match vr {
                vr::TIP_VELOCITY => d.tip_velocity(x),
                _ => d.tip_acceleration_now(x),
            });
        }
        if let Some(which) = self.output(vr) {
            self.prepare().ok()?;
            let d = self.dynamics();
            return Some(match which {
                ArmOutput::TipX => d.tip_position(x).0,
                ArmOutput::TipY => d.tip_position(x).1,
                ArmOutput::TipDeflection => d.tip_deflection(x),
                ArmOutput::Energy => d.energy(x),
                ArmOutput::AngularMomentum => d.angular_momentum(x),
            });
        }
        // After the outputs: it parses the variable's name, which an output read every step
        // need not pay for.
        if let Some((table, j)) = self.calculated(vr) {
            self.prepare().ok()?;
            let (a, clamped, free) = self.frequencies.as_ref()?;
            return [a, clamped, free][table].get(j).copied();
        }
        self.parameter(vr).map(|p| *p)
    }

    #[inline]
    fn check_real(&self, vr: u32, value: f64) -> Result<(), Rejection> {
        // The hot path (the torque, every step): one comparison, the rest out of line.
        match vr == vr::TORQUE && value.is_finite() {
            true => Ok(()),
            false => self.check_real_rest(vr, value),
        }
    }

    fn set_real(&mut self, vr: u32, value: f64) -> Result<(), Rejection> {
        self.check_real(vr, value)?;
        self.set_checked_real(vr, value)
    }

    fn set_finite_inputs(&mut self, vrs: &[u32], values: &[f64]) -> bool {
        let all = vrs
            .iter()
            .zip(values)
            .all(|(&vr, v)| vr == vr::TORQUE && v.is_finite());
        if let (true, Some(&torque)) = (all, values.last()) {
            self.torque = torque;
            if let Some(d) = self.dynamics.as_mut() {
                d.torque = torque;
            }
        }
        all
    }

    fn set_checked_real(&mut self, vr: u32, value: f64) -> Result<(), Rejection> {
        if vr == vr::TORQUE {
            self.torque = value;
            if let Some(d) = self.dynamics.as_mut() {
                d.torque = value;
            }
            return Ok(());
        }
        let slot = self
            .parameter(vr)
            .ok_or_else(|| Rejection::Error(format!("value reference {vr} is not settable")))?;
        *slot = value;
        self.dynamics = None;
        Ok(())
    }

    fn get_integer(&mut self, vr: u32) -> Option<i32> {
        self.options.get_integer(self.interface, vr)
    }

    fn check_integer(&self, vr: u32, value: i32) -> Result<(), Rejection> {
        Options::check_integer(self.interface, vr, value)
    }

    fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), Rejection> {
        self.options.set_integer(self.interface, vr, value)?;
        self.dynamics = None;
        Ok(())
    }

    fn get_boolean(&mut self, vr: u32) -> Option<bool> {
        self.options.get_boolean(self.interface, vr)
    }

    fn set_boolean(&mut self, vr: u32, value: bool) -> Result<(), Rejection> {
        self.options.set_boolean(self.interface, vr, value)?;
        self.dynamics = None;
        Ok(())
    }

    fn start_states(&self, x: &mut [f64]) {
        x[0] = self.theta_start;
        x[1..=self.n()].copy_from_slice(&self.delta_start);
        // The clamp holds the hub at rest whatever theta_dot_start says.
        x[self.n() + 1] = match self.options.hub_clamped {
            true => 0.0,
            false => self.theta_dot_start,
        };
        x[self.n() + 2..].copy_from_slice(&self.delta_dot_start);
    }

    fn start_parameter(&self, vr: u32) -> Option<usize> {
        match vr {
            vr::THETA_START => Some(0),
            vr::THETA_DOT_START => Some(self.n() + 1),
            _ => match indexed(self.interface.find(BaseType::Real, vr)?.name)? {
                ("delta_start", j) if j < self.n() => Some(1 + j),
                ("delta_dot_start", j) if j < self.n() => Some(self.n() + 2 + j),
                _ => None,
            },
        }
    }

    fn prepare(&mut self) -> Result<(), String> {
        if self.dynamics.is_none() {
            let arm = self.options.arm(&self.params)?;
            let mut d =
                ArmDynamics::with_options(&arm.params, self.options.model, &self.options.physics)
                    .map_err(|e| e.0)?;
            self.clamp = match self.options.hub_clamped {
                true => Some(ClampedHub::new(
                    &arm.params,
                    self.options.model,
                    &self.options.physics,
                    self.theta_start,
                )?),
                false => None,
            };
            self.frequencies = Some((arm.params.a, arm.omega_clamped, arm.omega_free));
            d.torque = self.torque;
            self.dynamics = Some(d);
        }
        Ok(())
    }

    fn validity_rules(&self) -> &'static [ValidityRule] {
        &RULES
    }

    fn breaches(&mut self, t: f64, x: &[f64]) -> Breaches {
        let hard = self.hard_breaches(x);
        self.breaches_given(t, x, hard)
    }

    fn breaches_inside_hard(&mut self, t: f64, x: &[f64]) -> Breaches {
        self.breaches_given(t, x, Breaches::NONE)
    }

    fn hard_breaches(&self, x: &[f64]) -> Breaches {
        // Every step's end meets them: the two-mode arm's state gets its copy with the length
        // known, the finite check without a branch per element.
        match (self.n(), x.len()) {
            (2, 6) => self.hard_breaches_n(2, &x[..6]),
            (n, _) => self.hard_breaches_n(n, x),
        }
    }

    fn explain_breach(&self, rule: usize, x: &[f64]) -> String {
        // No percent sign in the messages: some importers pass them through printf twice.
        let l = self.params.l;
        let w = self
            .dynamics
            .as_ref()
            .map_or(f64::NAN, |d| d.tip_deflection(x));
        match rule {
            SMALL_DEFLECTION => format!(
                "the tip deflection |w(L)| = {:.4} m exceeds {SMALL_DEFLECTION_SHARE} L = {:.4} m: beyond the small-deflection range the equations are derived for (small slopes, no axial strain)",
                w.abs(),
                SMALL_DEFLECTION_SHARE * l
            ),
            HUB_SPEED => {
                let omega = self.frequencies.as_ref().map_or(f64::NAN, |f| f.1[0]);
                format!(
                    "the hub speed |theta_dot| = {:.3} rad/s passes {HUB_SPEED_SHARE} x the first clamped frequency {omega:.3} rad/s: without geometric_stiffening the rotating beam softens (omega^2 = omega_0^2 - theta_dot^2) and buckles at omega_0; set geometric_stiffening = true",
                    x[self.n() + 1].abs()
                )
            }
            CREATED_ENERGY => format!(
                "the paper's equations (model = 1) have created {:.3e} J from nothing since the start, {:.3} of the most kinetic and elastic energy the arm has held ({:.3e} J; the limit is {SPURIOUS_SHARE}): they are not energy-consistent (g1 = 0, M independent of delta) and run away with a light hub (J_h = {}); model = 2 (full) conserves energy",
                self.spurious_work,
                self.spurious_work.abs() / self.energy_max,
                self.energy_max,
                self.params.j_h
            ),
            TIP_DEFLECTION_LIMIT => format!(
                "the tip deflection |w(L)| = {:.4e} m exceeds tip_deflection_limit x L = {:.4} m: the assumed-modes beam has no meaning there",
                w.abs(),
                self.options.tip_deflection_limit * l
            ),
            _ => {
                let names = self.interface.states.iter().zip(x).find(|(_, v)| !v.is_finite());
                let (name, v) = names.map_or(("?", f64::NAN), |(&r, &v)| {
                    (self.interface.find(BaseType::Real, r).map_or("?", |v| v.name), v)
                });
                format!("the state {name} = {v} is not finite: the equations cannot be evaluated")
            }
        }
    }

    fn is_initialized(&self) -> bool {
        self.initialized
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        self.prepare()?;
        self.spurious_work = 0.0;
        self.spurious_sample = None;
        self.energy_max = 0.0;
        self.initialized = true;
        Ok(())
    }

    fn derivatives(&self, x: &[f64], dx: &mut [f64]) {
        use crate::integrator::OdeSystem;
        match &self.clamp {
            Some(c) => c.derivatives(x, dx),
            None => self.dynamics().rhs(x, dx),
        }
    }

    fn derivatives_directional(&self, x: &[f64], dx: &[f64], du: &[f64], out: &mut [f64]) {
        match &self.clamp {
            Some(c) => c.derivatives_directional(dx, out),
            None => self.dynamics().rhs_directional(x, dx, du[0], out),
        }
    }

    fn output_directional(&self, vr: u32, x: &[f64], dx: &[f64], du: &[f64]) -> Option<f64> {
        let d = self.dynamics.as_ref()?;
        if let Some(c) = &self.clamp {
            let mut d_dx = [0.0; STATES_MAX];
            let d_dx = &mut d_dx[..x.len()];
            c.derivatives_directional(dx, d_dx);
            match vr {
                vr::HUB_REACTION_TORQUE => return Some(c.reaction_directional(x, dx, d_dx, du[0])),
                // theta'' and theta' held at zero: the tip's acceleration is w''(L).
                vr::TIP_ACCELERATION => {
                    let n = self.n();
                    let acc = d.phi_tip.iter().zip(&d_dx[n + 2..]).map(|(p, a)| p * a);
                    return Some(acc.sum());
                }
                _ => {}
            }
        }
        match vr {
            vr::HUB_REACTION_TORQUE => Some(0.0),
            vr::TIP_VELOCITY => Some(d.tip_velocity_directional(x, dx)),
            // The one output the torque reaches directly: the tip's acceleration.
            vr::TIP_ACCELERATION => Some(d.tip_acceleration_directional(x, dx, du[0])),
            _ => Some(d.output_directional(self.output(vr)?, x, dx)),
        }
    }

    fn clone_box(&self) -> Box<dyn Block> {
        Box::new(self.clone())
    }

    fn save(&self, w: &mut Writer) {
        self.params.save(w);
        for v in [
            self.theta_start,
            self.theta_dot_start,
            self.torque,
            self.options.tip_deflection_limit,
        ] {
            w.f64(v);
        }
        w.i32(self.options.model.to_fmi());
        self.options.save(w);
        w.f64s(&self.delta_start);
        w.f64s(&self.delta_dot_start);
        w.u8(self.initialized as u8);
        let (t, p) = self.spurious_sample.unwrap_or((f64::NAN, f64::NAN));
        for v in [self.spurious_work, self.energy_max, t, p] {
            w.f64(v);
        }
    }

    fn load(&mut self, r: &mut Reader) -> Result<(), ReadError> {
        let mut fresh = FlexibleArm::blank(self.interface);
        fresh.params = ArmParams::load(r, self.n())?;
        fresh.theta_start = r.f64()?;
        fresh.theta_dot_start = r.f64()?;
        fresh.torque = r.f64()?;
        fresh.options.tip_deflection_limit = r.f64()?;
        let limit = fresh.options.tip_deflection_limit;
        if !(limit.is_finite() && limit > 0.0) {
            return Err(ReadError(
                "the state's tip_deflection_limit is not > 0".into(),
            ));
        }
        fresh.options.model = ModelVariant::from_fmi(r.i32()?)
            .ok_or_else(|| ReadError("unknown model variant".into()))?;
        fresh.options.load(r, self.n())?;
        fresh.delta_start.copy_from_slice(&r.f64s_exact(self.n())?);
        fresh
            .delta_dot_start
            .copy_from_slice(&r.f64s_exact(self.n())?);
        let starts = fresh.delta_start.iter().chain(&fresh.delta_dot_start);
        let values = [fresh.theta_start, fresh.theta_dot_start, fresh.torque];
        if !values.iter().chain(starts).all(|v| v.is_finite()) {
            return Err(ReadError("the state holds non-finite values".into()));
        }
        match r.u8()? {
            0 => {}
            1 => fresh
                .exit_initialization()
                .map_err(|e| ReadError(format!("parameters of the state: {e}")))?,
            other => return Err(ReadError(format!("unknown phase tag {other}"))),
        }
        let (work, energy_max, t, p) = (r.f64()?, r.f64()?, r.f64()?, r.f64()?);
        let finite = work.is_finite() && energy_max.is_finite() && energy_max >= 0.0;
        if !finite || t.is_nan() != p.is_nan() || t.is_infinite() || p.is_infinite() {
            return Err(ReadError(
                "the state's spurious-energy record is not finite".into(),
            ));
        }
        fresh.spurious_work = work;
        fresh.energy_max = energy_max;
        fresh.spurious_sample = (!t.is_nan()).then_some((t, p));
        *self = fresh;
        Ok(())
    }
}
