//! The ArmController FMU's model: the paper's two laws as a direct-feedthrough block. The
//! torque is a pure function of the inputs, evaluated when it is read, so a master can set the
//! plant's outputs and read the torque at the same communication point.

use crate::arm::{ArmMatrices, ArmParams};
use crate::control::composite::{ArmMeasurement, CompositeDesign, ControlParams, Reference};
use crate::integrator::Tolerance;
use crate::interface::arm_controller::{vr, INTERFACE};
use crate::interface::{BaseType, Interface};
use crate::model::{option_item, Model, Rejection, StepStopped};
use crate::snapshot::{ReadError, Reader, Writer};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Law {
    ComputedTorque,
    Composite,
}

impl Law {
    fn from_fmi(v: i32) -> Option<Law> {
        match v {
            1 => Some(Law::ComputedTorque),
            2 => Some(Law::Composite),
            _ => None,
        }
    }

    fn to_fmi(self) -> i32 {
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
}

#[derive(Debug, Clone)]
pub struct ArmController {
    law: Law,
    gains: ControlParams,
    plant: ArmParams,
    /// theta_ref, theta_ref_dot, theta_ref_ddot, theta, theta_dot, delta[1..2], delta_dot[1..2].
    inputs: [f64; 9],
    designed: Option<Designed>,
    initialized: bool,
}

const INPUTS: [u32; 9] = [
    vr::THETA_REF,
    vr::THETA_REF_DOT,
    vr::THETA_REF_DDOT,
    vr::THETA,
    vr::THETA_DOT,
    vr::DELTA_1,
    vr::DELTA_2,
    vr::DELTA_DOT_1,
    vr::DELTA_DOT_2,
];

fn law_item(vr: u32, value: i32) -> Result<Law, Rejection> {
    let items = "1 = computed_torque, 2 = composite";
    option_item(vr, vr::LAW, value, Law::from_fmi, "law", items)
}

/// The slot of an input in `inputs`: the references are 1..=9 in INPUTS' order (checked by a test).
#[inline]
fn input_index(vr: u32) -> Option<usize> {
    let i = vr.wrapping_sub(INPUTS[0]) as usize;
    (i < INPUTS.len() && INPUTS[i] == vr).then_some(i)
}

impl ArmController {
    pub fn blank() -> Self {
        ArmController {
            law: Law::Composite,
            gains: ControlParams::paper(),
            plant: ArmParams::paper(),
            inputs: [0.0; 9],
            designed: None,
            initialized: false,
        }
    }

    pub fn create() -> Box<dyn Model> {
        crate::model::with_start_values(Box::new(Self::blank()))
    }

    fn design(&mut self) -> Result<&Designed, String> {
        if self.designed.is_none() {
            self.plant.validate().map_err(|e| e.0)?;
            let mats = ArmMatrices::new(&self.plant);
            let design = CompositeDesign::new(&mats, &self.gains).map_err(|e| e.to_string())?;
            let fast_pole_max = design
                .fast_eigenvalues
                .iter()
                .map(|l| l.norm())
                .fold(0.0, f64::max)
                / design.epsilon;
            self.designed = Some(Designed {
                omega_clamped: mats.clamped_frequencies(true),
                fast_pole_max,
                design,
            });
        }
        Ok(self.designed.as_ref().unwrap())
    }

    /// (torque, slow part, fast part) for the current inputs.
    fn torques(&mut self) -> Option<(f64, f64, f64)> {
        let [theta_ref, theta_ref_dot, theta_ref_ddot, theta, theta_dot, d1, d2, dd1, dd2] =
            self.inputs;
        let law = self.law;
        let design = &self.design().ok()?.design;
        let reference = Reference {
            theta: theta_ref,
            theta_dot: theta_ref_dot,
            theta_ddot: theta_ref_ddot,
        };
        let measured = ArmMeasurement {
            theta,
            theta_dot,
            delta: &[d1, d2],
            delta_dot: &[dd1, dd2],
        };
        let slow = design.computed_torque(reference, &measured);
        let fast = match law {
            Law::ComputedTorque => 0.0,
            Law::Composite => design.fast_torque(slow, &measured),
        };
        Some((slow + fast, slow, fast))
    }

    fn parameter(&mut self, vr: u32) -> Option<&mut f64> {
        let g = &mut self.gains;
        match vr {
            vr::K_P => Some(&mut g.k_p),
            vr::K_V => Some(&mut g.k_v),
            vr::Q => Some(&mut g.q),
            vr::R => Some(&mut g.r),
            _ => self
                .plant
                .named_mut(INTERFACE.find(BaseType::Real, vr)?.name),
        }
    }

    fn calculated(&mut self, vr: u32) -> Option<f64> {
        let d = self.design().ok()?;
        Some(match vr {
            vr::K_PF_1 => d.design.k_pf[0],
            vr::K_PF_2 => d.design.k_pf[1],
            vr::K_VF_1 => d.design.k_vf[0],
            vr::K_VF_2 => d.design.k_vf[1],
            vr::EPSILON => d.design.epsilon,
            vr::OMEGA_CLAMPED_1 => d.omega_clamped[0],
            vr::OMEGA_CLAMPED_2 => d.omega_clamped[1],
            vr::FAST_POLE_MAX => d.fast_pole_max,
            _ => return None,
        })
    }
}

impl Model for ArmController {
    fn interface(&self) -> &'static Interface {
        &INTERFACE
    }

    fn get_real(&mut self, vr: u32) -> Option<f64> {
        if let Some(i) = input_index(vr) {
            return Some(self.inputs[i]);
        }
        match vr {
            vr::TORQUE => self.torques().map(|t| t.0),
            vr::TORQUE_SLOW => self.torques().map(|t| t.1),
            vr::TORQUE_FAST => self.torques().map(|t| t.2),
            _ => self
                .parameter(vr)
                .map(|p| *p)
                .or_else(|| self.calculated(vr)),
        }
    }

    fn check_real(&self, vr: u32, value: f64) -> Result<(), Rejection> {
        // The hot path (every input, every step) is the finite value: no look-up for it.
        if value.is_finite() {
            return Ok(());
        }
        let name = INTERFACE.find(BaseType::Real, vr).map_or("?", |v| v.name);
        match input_index(vr) {
            Some(i) => Err(Rejection::Discard(format!(
                "input {name} = {value} must be finite; kept {}",
                self.inputs[i]
            ))),
            None => Err(Rejection::Error(format!(
                "parameter {name} = {value} must be finite"
            ))),
        }
    }

    fn set_real(&mut self, vr: u32, value: f64) -> Result<(), Rejection> {
        self.check_real(vr, value)?;
        if let Some(i) = input_index(vr) {
            self.inputs[i] = value;
            return Ok(());
        }
        let slot = self
            .parameter(vr)
            .ok_or_else(|| Rejection::Error(format!("value reference {vr} is not settable")))?;
        let previous = std::mem::replace(slot, value);
        self.designed = None;
        // A tunable gain changed while running: the new design must hold, or nothing changes.
        if self.initialized {
            if let Err(why) = self.design() {
                *self.parameter(vr).expect("found above") = previous;
                self.designed = None;
                self.design().expect("the previous design held");
                return Err(Rejection::Error(why));
            }
        }
        Ok(())
    }

    fn get_integer(&mut self, vr: u32) -> Option<i32> {
        (vr == vr::LAW).then(|| self.law.to_fmi())
    }

    fn check_integer(&self, vr: u32, value: i32) -> Result<(), Rejection> {
        law_item(vr, value).map(|_| ())
    }

    fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), Rejection> {
        self.law = law_item(vr, value)?;
        Ok(())
    }

    fn is_initialized(&self) -> bool {
        self.initialized
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        self.design()?;
        self.initialized = true;
        Ok(())
    }

    fn do_step(&mut self, _t: f64, _h: f64, _tolerance: Tolerance) -> Result<(), StepStopped> {
        // No state: the torque follows the inputs at every communication point.
        Ok(())
    }

    fn clone_box(&self) -> Box<dyn Model> {
        Box::new(self.clone())
    }

    fn save(&self, w: &mut Writer) {
        w.i32(self.law.to_fmi());
        let g = &self.gains;
        let p = &self.plant;
        for v in [
            g.k_p,
            g.k_v,
            g.q,
            g.r,
            p.j_h,
            p.m_beam,
            p.m_payload,
            p.j_payload,
            p.l,
            p.ei,
        ] {
            w.f64(v);
        }
        w.f64s(&p.a);
        w.f64s(&self.inputs);
        w.u8(self.initialized as u8);
    }

    fn load(&mut self, r: &mut Reader) -> Result<(), ReadError> {
        let mut fresh = ArmController::blank();
        fresh.law =
            Law::from_fmi(r.i32()?).ok_or_else(|| ReadError("unknown control law".into()))?;
        let g = &mut fresh.gains;
        let p = &mut fresh.plant;
        for slot in [
            &mut g.k_p,
            &mut g.k_v,
            &mut g.q,
            &mut g.r,
            &mut p.j_h,
            &mut p.m_beam,
            &mut p.m_payload,
            &mut p.j_payload,
            &mut p.l,
            &mut p.ei,
        ] {
            *slot = r.f64()?;
        }
        p.a = r.f64s_exact(2)?;
        let inputs = r.f64s_exact(9)?;
        fresh.inputs.copy_from_slice(&inputs);
        if !fresh.inputs.iter().all(|v| v.is_finite()) {
            return Err(ReadError("the state holds non-finite inputs".into()));
        }
        if r.u8()? == 1 {
            fresh
                .exit_initialization()
                .map_err(|e| ReadError(format!("parameters of the state: {e}")))?;
        }
        *self = fresh;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn input_index_finds_every_input_and_nothing_else() {
        for (i, &vr) in INPUTS.iter().enumerate() {
            assert_eq!(input_index(vr), Some(i));
        }
        for v in INTERFACE.variables {
            assert_eq!(input_index(v.vr), INPUTS.iter().position(|&r| r == v.vr));
        }
        assert_eq!(input_index(u32::MAX), None);
        assert_eq!(input_index(0), None);
    }
}
