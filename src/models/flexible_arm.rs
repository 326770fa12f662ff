//! The FlexibleArm FMU's model: maps value references onto the arm's parameters and outputs,
//! and exposes the equations of motion (`arm::dynamics`) and their exact Jacobian
//! (`arm::jacobian`) to the FMI layer, which owns the state and integrates it.

use crate::arm::jacobian::ArmOutput;
use crate::arm::{ArmDynamics, ArmParams, ModelVariant};
use crate::interface::flexible_arm::{vr, INTERFACE, MODES};
use crate::interface::{BaseType, Interface};
use crate::model::{option_item, Model, Rejection};
use crate::snapshot::{ReadError, Reader, Writer};

#[derive(Debug, Clone)]
pub struct FlexibleArm {
    params: ArmParams,
    variant: ModelVariant,
    theta_start: f64,
    theta_dot_start: f64,
    torque: f64,
    /// The equations for the present parameters, built by `prepare` (dropped when one changes).
    dynamics: Option<ArmDynamics>,
    initialized: bool,
}

impl FlexibleArm {
    /// The model before start values; `model::with_start_values` gives the FMU's defaults.
    pub fn blank() -> Self {
        FlexibleArm {
            params: ArmParams {
                a: vec![0.0; MODES],
                ..ArmParams::paper()
            },
            variant: ModelVariant::Paper,
            theta_start: 0.0,
            theta_dot_start: 0.0,
            torque: 0.0,
            dynamics: None,
            initialized: false,
        }
    }

    pub fn create() -> Box<dyn Model> {
        crate::model::with_start_values(Box::new(Self::blank()))
    }

    fn dynamics(&self) -> &ArmDynamics {
        self.dynamics
            .as_ref()
            .expect("the FMI layer prepares the model before evaluating it")
    }

    fn parameter(&mut self, vr: u32) -> Option<&mut f64> {
        match vr {
            vr::THETA_START => Some(&mut self.theta_start),
            vr::THETA_DOT_START => Some(&mut self.theta_dot_start),
            _ => self
                .params
                .named_mut(INTERFACE.find(BaseType::Real, vr)?.name),
        }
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

fn variant_item(vr: u32, value: i32) -> Result<ModelVariant, Rejection> {
    let items = "1 = paper, 2 = full";
    option_item(vr, vr::MODEL, value, ModelVariant::from_fmi, "model", items)
}

impl Model for FlexibleArm {
    fn interface(&self) -> &'static Interface {
        &INTERFACE
    }

    fn get_real(&mut self, vr: u32, x: &[f64]) -> Option<f64> {
        if vr == vr::TORQUE {
            return Some(self.torque);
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
        self.parameter(vr).map(|p| *p)
    }

    fn check_real(&self, vr: u32, value: f64) -> Result<(), Rejection> {
        if vr == vr::TORQUE {
            return match value.is_finite() {
                true => Ok(()),
                false => Err(Rejection::Discard(format!(
                    "input torque = {value} must be finite; kept {}",
                    self.torque
                ))),
            };
        }
        let name = INTERFACE.find(BaseType::Real, vr).map_or("?", |v| v.name);
        match vr {
            vr::THETA_START | vr::THETA_DOT_START if value.is_finite() => Ok(()),
            vr::THETA_START | vr::THETA_DOT_START => Err(Rejection::Error(format!(
                "parameter {name} = {value} must be finite"
            ))),
            _ => ArmParams::check_named(name, value).map_err(|e| Rejection::Error(e.0)),
        }
    }

    fn set_real(&mut self, vr: u32, value: f64) -> Result<(), Rejection> {
        self.check_real(vr, value)?;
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
        (vr == vr::MODEL).then(|| self.variant.to_fmi())
    }

    fn check_integer(&self, vr: u32, value: i32) -> Result<(), Rejection> {
        variant_item(vr, value).map(|_| ())
    }

    fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), Rejection> {
        self.variant = variant_item(vr, value)?;
        self.dynamics = None;
        Ok(())
    }

    fn start_states(&self, x: &mut [f64]) {
        x.fill(0.0);
        x[0] = self.theta_start;
        x[MODES + 1] = self.theta_dot_start;
    }

    fn start_parameter(&self, vr: u32) -> Option<usize> {
        match vr {
            vr::THETA_START => Some(0),
            vr::THETA_DOT_START => Some(MODES + 1),
            _ => None,
        }
    }

    fn prepare(&mut self) -> Result<(), String> {
        if self.dynamics.is_none() {
            let mut d = ArmDynamics::new(&self.params, self.variant).map_err(|e| e.0)?;
            d.torque = self.torque;
            self.dynamics = Some(d);
        }
        Ok(())
    }

    fn is_initialized(&self) -> bool {
        self.initialized
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        self.prepare()?;
        self.initialized = true;
        Ok(())
    }

    fn derivatives(&self, x: &[f64], dx: &mut [f64]) {
        use crate::integrator::OdeSystem;
        self.dynamics().rhs(x, dx);
    }

    fn derivatives_directional(&self, x: &[f64], dx: &[f64], du: &[f64], out: &mut [f64]) {
        self.dynamics().rhs_directional(x, dx, du[0], out);
    }

    fn output_directional(&self, vr: u32, x: &[f64], dx: &[f64], _du: &[f64]) -> Option<f64> {
        // No output depends on the torque directly: the arm has no feedthrough.
        let which = self.output(vr)?;
        Some(self.dynamics.as_ref()?.output_directional(which, x, dx))
    }

    fn clone_box(&self) -> Box<dyn Model> {
        Box::new(self.clone())
    }

    fn save(&self, w: &mut Writer) {
        self.params.save(w);
        for v in [self.theta_start, self.theta_dot_start, self.torque] {
            w.f64(v);
        }
        w.i32(self.variant.to_fmi());
        w.u8(self.initialized as u8);
    }

    fn load(&mut self, r: &mut Reader) -> Result<(), ReadError> {
        let mut fresh = FlexibleArm::blank();
        fresh.params = ArmParams::load(r, MODES)?;
        fresh.theta_start = r.f64()?;
        fresh.theta_dot_start = r.f64()?;
        fresh.torque = r.f64()?;
        fresh.variant = ModelVariant::from_fmi(r.i32()?)
            .ok_or_else(|| ReadError("unknown model variant".into()))?;
        let values = [fresh.theta_start, fresh.theta_dot_start, fresh.torque];
        if !values.iter().all(|v| v.is_finite()) {
            return Err(ReadError("the state holds non-finite values".into()));
        }
        match r.u8()? {
            0 => {}
            1 => fresh
                .exit_initialization()
                .map_err(|e| ReadError(format!("parameters of the state: {e}")))?,
            other => return Err(ReadError(format!("unknown phase tag {other}"))),
        }
        *self = fresh;
        Ok(())
    }
}
