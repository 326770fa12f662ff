//! The ArmController FMU's model: the paper's two laws as a direct-feedthrough block without
//! states. The torque is a pure function of the inputs (linear without the plant options),
//! evaluated when it is read, so a master can set the plant's outputs and read the torque at the
//! same communication point; its gradient (`control::law_gradient`) is the exact directional
//! derivative. The plant options it follows (the equations `model`, gravity, damping,
//! stiffening, the mode shapes) carry the plant's names and defaults; the arm's matrices and
//! frequencies come from the code the plant uses (`Options::arm`), and leaving
//! initialization requires the design's linearized loop on the plant's own equations to be
//! stable about the target (`control::closed_loop`).

use super::options::Options;
use crate::arm::{ArmDynamics, ArmParams, ModelVariant};
use crate::block::{Block, Rejection};
use crate::byte_codec::{ReadError, Reader, Writer};
use crate::control::closed_loop;
use crate::control::composite::{split_inputs, CompositeDesign, ControlParams};
use crate::interface::arm_controller::vr;
use crate::interface::{BaseType, Interface};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Law {
    ComputedTorque,
    Composite,
}

impl Law {
    pub(crate) fn from_fmi(v: i32) -> Option<Law> {
        match v {
            1 => Some(Law::ComputedTorque),
            2 => Some(Law::Composite),
            _ => None,
        }
    }

    pub(crate) fn to_fmi(self) -> i32 {
        match self {
            Law::ComputedTorque => 1,
            Law::Composite => 2,
        }
    }
}

/// The design and the figures derived with it, built from the parameters when first needed.
#[derive(Debug, Clone)]
struct Designed {
    design: CompositeDesign,
    omega_clamped: Vec<f64>,
    fast_pole_max: f64,
    /// The plant's equations for these parameters, options and `model`, exactly as the plant
    /// FMU builds them: the loop is checked on them.
    plant: ArmDynamics,
    /// The hub angle the design holds (`CompositeDesign::for_plant`'s target).
    target: f64,
}

#[derive(Debug, Clone)]
pub struct ArmController {
    /// This FMU's description: which of the variants (1 to 8 modes, or the two-mode default).
    interface: &'static Interface,
    slots: InputSlots,
    gains: ControlParams,
    plant: ArmParams,
    /// `law`, and the plant options the design and the laws follow (see
    /// `CompositeDesign::with_options`): `model`, the equations designed on, and the physics.
    options: Options,
    /// theta_ref, theta_ref_dot, theta_ref_ddot, theta, theta_dot, delta[1..], delta_dot[1..]:
    /// `Interface::inputs` in order.
    inputs: Vec<f64>,
    designed: Option<Designed>,
    /// The target the design was made for when initialization ended (theta_ref then): the
    /// gains stay those of that target while the reference moves.
    design_target: f64,
    initialized: bool,
}

/// The longest input vector of any variant: 5 + 2 x the most modes.
const MAX_INPUTS: usize = 5 + 2 * crate::arm::dynamics::MAX_MODES;

/// Where a value reference lies among the inputs (`Interface::inputs`, in order).
#[derive(Debug, Clone, Copy)]
struct InputSlots {
    interface: &'static Interface,
    /// Whether the inputs are numbered consecutively from the first (the two-mode FMU's): then
    /// an input's slot is its offset from the first and a reference past them is none, one
    /// comparison either way; the variants' are found by search.
    consecutive: bool,
}

impl InputSlots {
    fn new(interface: &'static Interface) -> Self {
        let inputs = interface.inputs;
        let consecutive = inputs
            .iter()
            .enumerate()
            .all(|(i, &r)| r.wrapping_sub(inputs[0]) as usize == i);
        InputSlots {
            interface,
            consecutive,
        }
    }

    /// The slot of an input in `inputs` (the order of `Interface::inputs`).
    #[inline]
    fn index(self, vr: u32) -> Option<usize> {
        let inputs = self.interface.inputs;
        if self.consecutive {
            let i = vr.wrapping_sub(inputs[0]) as usize;
            return (i < inputs.len()).then_some(i);
        }
        inputs.iter().position(|&r| r == vr)
    }
}

impl ArmController {
    pub fn blank(interface: &'static Interface) -> Self {
        ArmController {
            interface,
            slots: InputSlots::new(interface),
            gains: ControlParams::paper(),
            plant: ArmParams {
                a: vec![0.0; interface.modes],
                ..ArmParams::paper()
            },
            options: Options {
                model: ModelVariant::Full,
                ..Options::new(interface.modes)
            },
            inputs: vec![0.0; interface.inputs.len()],
            designed: None,
            design_target: 0.0,
            initialized: false,
        }
    }

    /// The target the design is made for: theta_ref until initialization ends, then fixed.
    fn target(&self) -> f64 {
        match self.initialized {
            true => self.design_target,
            false => self.inputs[0],
        }
    }

    pub fn create(interface: &'static Interface) -> Box<dyn Block> {
        crate::block::with_start_values(Box::new(Self::blank(interface)))
    }

    /// The design for the present parameters and target, built when first needed: every torque
    /// read finds it built, so only the check that it still fits is on that path.
    #[inline]
    fn design(&mut self) -> Result<&Designed, String> {
        let target = self.target();
        let depends = CompositeDesign::depends_on_target(&self.options.physics);
        let fits = |d: &Designed| !depends || d.target == target;
        if !self.designed.as_ref().is_some_and(fits) {
            self.redesign(target)?;
        }
        Ok(self.designed.as_ref().expect("designed above"))
    }

    /// `design` when there is none for these parameters and `target`.
    #[cold]
    #[inline(never)]
    fn redesign(&mut self, target: f64) -> Result<(), String> {
        self.designed = None;
        let physics = &self.options.physics;
        let arm = self.options.arm(&self.plant)?;
        let design =
            CompositeDesign::for_plant(&arm.mats, &self.gains, physics, self.options.model, target)
                .map_err(|e| e.to_string())?;
        let plant =
            ArmDynamics::with_options(&arm.params, self.options.model, physics).map_err(|e| e.0)?;
        let fast_pole_max = design
            .fast_eigenvalues
            .iter()
            .map(|l| l.norm())
            .fold(0.0, f64::max)
            / design.epsilon;
        self.designed = Some(Designed {
            omega_clamped: arm.omega_clamped,
            fast_pole_max,
            design,
            plant,
            target,
        });
        Ok(())
    }

    /// The design, with its continuous-time loop on the plant's equations stable about the
    /// target theta_ref (`control::closed_loop`); why not, with the numbers.
    fn checked_design(&mut self) -> Result<(), String> {
        let theta_ref = self.target();
        let composite = self.options.law == Law::Composite;
        let model = self.options.model.to_fmi();
        let d = self.design()?;
        closed_loop::check(&d.design, composite, &d.plant, theta_ref)
            .map(|_| ())
            .map_err(|e| {
                let law = if composite {
                    "composite"
                } else {
                    "computed_torque"
                };
                format!("law = {law} with model = {model}: {e}")
            })
    }

    /// (torque, slow part, fast part) for the current inputs, or why the law has none there.
    fn torques(&mut self) -> Result<(f64, f64, f64), String> {
        let law = self.options.law;
        self.design()?;
        let design = &self.designed.as_ref().expect("designed above").design;
        let (reference, measured) = split_inputs(&self.inputs, self.interface.modes);
        let slow = design.computed_torque(reference, &measured);
        let fast = match law {
            Law::ComputedTorque => 0.0,
            Law::Composite => design
                .fast_torque(slow, &measured)
                .map_err(|e| e.to_string())?,
        };
        Ok((slow + fast, slow, fast))
    }

    /// `set_finite_inputs` of an FMU whose inputs are numbered consecutively: the slot is the
    /// offset from the first input, every value checked without a branch, then all stored.
    #[inline(always)]
    fn set_consecutive_inputs(&mut self, vrs: &[u32], values: &[f64]) -> bool {
        let (first, len) = (self.interface.inputs[0], self.inputs.len());
        let all = vrs.iter().zip(values).fold(true, |all, (&vr, v)| {
            all & v.is_finite() & ((vr.wrapping_sub(first) as usize) < len)
        });
        if all {
            for (&vr, &v) in vrs.iter().zip(values) {
                self.inputs[vr.wrapping_sub(first) as usize] = v;
            }
        }
        all
    }

    /// `set_checked_real` of a parameter: a tunable gain changed while running is designed at
    /// once.
    #[cold]
    #[inline(never)]
    fn set_parameter(&mut self, vr: u32, value: f64) -> Result<(), Rejection> {
        let slot = self
            .parameter(vr)
            .ok_or_else(|| Rejection::Error(format!("value reference {vr} is not settable")))?;
        let previous = std::mem::replace(slot, value);
        self.designed = None;
        // A tunable gain changed while running: the new design must hold, or nothing changes.
        if self.initialized {
            if let Err(why) = self.checked_design() {
                *self.parameter(vr).expect("found above") = previous;
                self.designed = None;
                self.design().expect("the previous design held");
                return Err(Rejection::Error(why));
            }
        }
        Ok(())
    }

    /// `check_real` past its hot path: an input that is not finite, the parameters.
    #[cold]
    #[inline(never)]
    fn check_real_rest(&self, vr: u32, value: f64) -> Result<(), Rejection> {
        if let Some(i) = self.slots.index(vr) {
            return Err(Rejection::Discard(format!(
                "input {} = {value} must be finite; kept {}",
                self.interface
                    .find(BaseType::Real, vr)
                    .map_or("?", |v| v.name),
                self.inputs[i]
            )));
        }
        let name = self
            .interface
            .find(BaseType::Real, vr)
            .map_or("?", |v| v.name);
        match vr {
            // The gains' signs and the weights are the design's to judge (it names the rule).
            vr::K_P | vr::K_V | vr::Q | vr::R if value.is_finite() => Ok(()),
            vr::K_P | vr::K_V | vr::Q | vr::R => Err(Rejection::Error(format!(
                "parameter {name} = {value} must be finite"
            ))),
            // The plant's parameters and options: the same ranges as the plant FMU's.
            _ => Options::check_real(self.interface, vr, value).unwrap_or_else(|| {
                ArmParams::check_named(name, value).map_err(|e| Rejection::Error(e.0))
            }),
        }
    }

    fn parameter(&mut self, vr: u32) -> Option<&mut f64> {
        let g = &mut self.gains;
        match vr {
            vr::K_P => Some(&mut g.k_p),
            vr::K_V => Some(&mut g.k_v),
            vr::Q => Some(&mut g.q),
            vr::R => Some(&mut g.r),
            _ => {
                let name = self.interface.find(BaseType::Real, vr)?.name;
                match Options::declares_real(self.interface, vr) {
                    true => self.options.real_mut(self.interface, vr),
                    false => self.plant.named_mut(name),
                }
            }
        }
    }

    fn calculated(&mut self, vr: u32) -> Option<f64> {
        let name = self.interface.find(BaseType::Real, vr)?.name;
        let d = self.design().ok()?;
        let (head, j) = crate::interface::indexed(name).unwrap_or((name, 0));
        match head {
            "k_pf" => d.design.k_pf.get(j).copied(),
            "k_vf" => d.design.k_vf.get(j).copied(),
            "omega_clamped" => d.omega_clamped.get(j).copied(),
            "epsilon" => Some(d.design.epsilon),
            "fast_pole_max" => Some(d.fast_pole_max),
            _ => None,
        }
    }
}

impl Block for ArmController {
    fn interface(&self) -> &'static Interface {
        self.interface
    }

    fn get_real(&mut self, vr: u32, _x: &[f64]) -> Option<f64> {
        if let Some(i) = self.slots.index(vr) {
            return Some(self.inputs[i]);
        }
        match vr {
            vr::TORQUE => self.torques().ok().map(|t| t.0),
            vr::TORQUE_SLOW => self.torques().ok().map(|t| t.1),
            vr::TORQUE_FAST => self.torques().ok().map(|t| t.2),
            _ => self
                .parameter(vr)
                .map(|p| *p)
                .or_else(|| self.calculated(vr)),
        }
    }

    #[inline]
    fn check_real(&self, vr: u32, value: f64) -> Result<(), Rejection> {
        // The hot path (every input, every step): one comparison, the rest out of line.
        match self.slots.index(vr) {
            Some(_) if value.is_finite() => Ok(()),
            _ => self.check_real_rest(vr, value),
        }
    }

    fn set_real(&mut self, vr: u32, value: f64) -> Result<(), Rejection> {
        self.check_real(vr, value)?;
        self.set_checked_real(vr, value)
    }

    fn set_finite_inputs(&mut self, vrs: &[u32], values: &[f64]) -> bool {
        let slots = self.slots;
        if slots.consecutive {
            // The measurement of the two-mode arm (six values, every step) gets its copy with
            // the length known.
            return match (<&[u32; 6]>::try_from(vrs), <&[f64; 6]>::try_from(values)) {
                (Ok(vrs), Ok(values)) => self.set_consecutive_inputs(vrs, values),
                _ => self.set_consecutive_inputs(vrs, values),
            };
        }
        let all = vrs
            .iter()
            .zip(values)
            .all(|(&vr, v)| v.is_finite() && slots.index(vr).is_some());
        if all {
            for (&vr, &v) in vrs.iter().zip(values) {
                if let Some(i) = slots.index(vr) {
                    self.inputs[i] = v;
                }
            }
        }
        all
    }

    #[inline]
    fn set_checked_real(&mut self, vr: u32, value: f64) -> Result<(), Rejection> {
        match self.slots.index(vr) {
            Some(i) => {
                self.inputs[i] = value;
                Ok(())
            }
            None => self.set_parameter(vr, value),
        }
    }

    fn get_integer(&mut self, vr: u32) -> Option<i32> {
        self.options.get_integer(self.interface, vr)
    }

    fn check_integer(&self, vr: u32, value: i32) -> Result<(), Rejection> {
        Options::check_integer(self.interface, vr, value)
    }

    fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), Rejection> {
        self.options.set_integer(self.interface, vr, value)?;
        // The law chooses between two torques of one design; every other option shapes it.
        if vr != vr::LAW {
            self.designed = None;
        }
        Ok(())
    }

    fn get_boolean(&mut self, vr: u32) -> Option<bool> {
        self.options.get_boolean(self.interface, vr)
    }

    fn set_boolean(&mut self, vr: u32, value: bool) -> Result<(), Rejection> {
        self.options.set_boolean(self.interface, vr, value)?;
        self.designed = None;
        Ok(())
    }

    fn why_unavailable(&mut self, vr: u32) -> Option<String> {
        match vr {
            vr::TORQUE | vr::TORQUE_SLOW | vr::TORQUE_FAST => self.torques().err(),
            _ => None,
        }
    }

    fn start_states(&self, _x: &mut [f64]) {}

    fn prepare(&mut self) -> Result<(), String> {
        self.design().map(|_| ())
    }

    fn is_initialized(&self) -> bool {
        self.initialized
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        self.checked_design()?;
        self.design_target = self.inputs[0];
        self.initialized = true;
        Ok(())
    }

    fn derivatives(&self, _x: &[f64], _dx: &mut [f64]) {}

    fn derivatives_directional(&self, _x: &[f64], _dx: &[f64], _du: &[f64], _out: &mut [f64]) {}

    fn output_directional(&self, vr: u32, _x: &[f64], _dx: &[f64], du: &[f64]) -> Option<f64> {
        let design = &self.designed.as_ref()?.design;
        let (mut slow, mut fast) = ([0.0; MAX_INPUTS], [0.0; MAX_INPUTS]);
        // Computed torque needs no quasi-steady deflection: its gradient exists where the
        // composite law's does not (the slow gradient is written either way).
        let fast_found = design.torque_gradients(&self.inputs, &mut slow, &mut fast);
        let along = |g: &[f64]| g.iter().zip(du).map(|(g, d)| g * d).sum::<f64>();
        let fast_part = match self.options.law {
            Law::ComputedTorque => 0.0,
            Law::Composite => {
                fast_found.ok()?;
                along(&fast)
            }
        };
        match vr {
            vr::TORQUE => Some(along(&slow) + fast_part),
            vr::TORQUE_SLOW => Some(along(&slow)),
            vr::TORQUE_FAST => Some(fast_part),
            _ => None,
        }
    }

    fn clone_box(&self) -> Box<dyn Block> {
        Box::new(self.clone())
    }

    fn save(&self, w: &mut Writer) {
        w.i32(self.options.law.to_fmi());
        let g = &self.gains;
        for v in [g.k_p, g.k_v, g.q, g.r] {
            w.f64(v);
        }
        self.plant.save(w);
        w.f64s(&self.inputs);
        self.options.save(w);
        w.i32(self.options.model.to_fmi());
        w.f64(self.design_target);
        w.u8(self.initialized as u8);
    }

    fn load(&mut self, r: &mut Reader) -> Result<(), ReadError> {
        let mut fresh = ArmController::blank(self.interface);
        fresh.options.law =
            Law::from_fmi(r.i32()?).ok_or_else(|| ReadError("unknown control law".into()))?;
        let g = &mut fresh.gains;
        for slot in [&mut g.k_p, &mut g.k_v, &mut g.q, &mut g.r] {
            *slot = r.f64()?;
        }
        fresh.plant = ArmParams::load(r, self.interface.modes)?;
        let inputs = r.f64s_exact(self.interface.inputs.len())?;
        fresh.inputs.copy_from_slice(&inputs);
        if !fresh.inputs.iter().all(|v| v.is_finite()) {
            return Err(ReadError("the state holds non-finite inputs".into()));
        }
        fresh.options.load(r, self.interface.modes)?;
        fresh.options.model = ModelVariant::from_fmi(r.i32()?)
            .ok_or_else(|| ReadError("unknown model variant".into()))?;
        fresh.design_target = r.f64()?;
        if !fresh.design_target.is_finite() {
            return Err(ReadError("the state's design target is not finite".into()));
        }
        match r.u8()? {
            0 => {}
            1 => {
                fresh.initialized = true;
                fresh
                    .checked_design()
                    .map_err(|e| ReadError(format!("parameters of the state: {e}")))?
            }
            other => return Err(ReadError(format!("unknown phase tag {other}"))),
        }
        *self = fresh;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interface::{arm_controller, ARM_CONTROLLER_MODES};

    #[test]
    fn input_slots_find_every_input_and_nothing_else() {
        let variants = std::iter::once(&arm_controller::INTERFACE).chain(ARM_CONTROLLER_MODES);
        for interface in variants {
            let inputs = interface.inputs;
            assert_eq!(inputs.len(), 5 + 2 * interface.modes);
            let slots = InputSlots::new(interface);
            // The two-mode FMU numbers its inputs 1 to 9; the variants' modal ones lie above 1000.
            let default = std::ptr::eq(interface, &arm_controller::INTERFACE);
            assert_eq!(slots.consecutive, default, "{}", interface.model_identifier);
            for (i, &vr) in inputs.iter().enumerate() {
                assert_eq!(slots.index(vr), Some(i));
            }
            for v in interface.variables {
                let expected = inputs.iter().position(|&r| r == v.vr);
                assert_eq!(slots.index(v.vr), expected, "{}", v.name);
            }
            assert_eq!(slots.index(u32::MAX), None);
        }
    }
}
