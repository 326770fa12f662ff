//! The FlexibleArm FMU's model: maps value references onto the arm's parameters, state and
//! outputs, and integrates over a communication step with the torque held.

use crate::arm::dynamics::MAX_MODES;
use crate::arm::{ArmDynamics, ArmParams, ModelVariant};
use crate::integrator::{Dopri5, Tolerance};
use crate::interface::flexible_arm::{vr, INTERFACE};
use crate::interface::{BaseType, Interface};
use crate::model::{option_item, Model, Rejection, StepStopped};
use crate::snapshot::{ReadError, Reader, Writer};

/// Room for the state of the largest supported number of modes.
const STATE_BUF: usize = 2 * (MAX_MODES + 1);

/// The arm after fmi2ExitInitializationMode: equations, state and integrator.
#[derive(Debug, Clone)]
struct Running {
    dynamics: ArmDynamics,
    y: Vec<f64>,
    solver: Dopri5,
}

#[derive(Debug, Clone)]
pub struct FlexibleArm {
    params: ArmParams,
    variant: ModelVariant,
    theta_start: f64,
    theta_dot_start: f64,
    torque: f64,
    running: Option<Running>,
}

impl FlexibleArm {
    /// The model before start values; `model::with_start_values` gives the FMU's defaults.
    pub fn blank() -> Self {
        FlexibleArm {
            params: ArmParams {
                a: vec![0.0; 2],
                ..ArmParams::paper()
            },
            variant: ModelVariant::Paper,
            theta_start: 0.0,
            theta_dot_start: 0.0,
            torque: 0.0,
            running: None,
        }
    }

    pub fn create() -> Box<dyn Model> {
        crate::model::with_start_values(Box::new(Self::blank()))
    }

    /// The state (theta, delta, theta_dot, delta_dot): integrated once running, else the start,
    /// written into `buf`. Never allocates: fmi2GetReal reads outputs through it.
    fn state<'a>(&'a self, buf: &'a mut [f64; STATE_BUF]) -> &'a [f64] {
        match &self.running {
            Some(r) => &r.y,
            None => {
                let n = self.params.modes();
                let y = &mut buf[..2 * (n + 1)];
                y.fill(0.0);
                y[0] = self.theta_start;
                y[n + 1] = self.theta_dot_start;
                y
            }
        }
    }

    fn output(&self, vr: u32) -> Option<f64> {
        match &self.running {
            Some(r) => self.output_of(vr, &r.y),
            None => {
                let mut buf = [0.0; STATE_BUF];
                self.output_of(vr, self.state(&mut buf))
            }
        }
    }

    fn output_of(&self, vr: u32, y: &[f64]) -> Option<f64> {
        let n = self.params.modes();
        let tip = |y: &[f64]| -> (f64, f64, f64) {
            match &self.running {
                Some(r) => {
                    let (x, yy) = r.dynamics.tip_position(y);
                    (x, yy, r.dynamics.tip_deflection(y))
                }
                None => (self.params.l * y[0].cos(), self.params.l * y[0].sin(), 0.0),
            }
        };
        Some(match vr {
            vr::THETA => y[0],
            vr::THETA_DOT => y[n + 1],
            vr::DELTA_1 => y[1],
            vr::DELTA_2 => y[2],
            vr::DELTA_DOT_1 => y[n + 2],
            vr::DELTA_DOT_2 => y[n + 3],
            vr::TIP_X => tip(y).0,
            vr::TIP_Y => tip(y).1,
            vr::TIP_DEFLECTION => tip(y).2,
            vr::ENERGY => self.running.as_ref()?.dynamics.energy(y),
            vr::ANGULAR_MOMENTUM => self.running.as_ref()?.dynamics.angular_momentum(y),
            _ => return None,
        })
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
}

fn variant_item(vr: u32, value: i32) -> Result<ModelVariant, Rejection> {
    let items = "1 = paper, 2 = full";
    option_item(vr, vr::MODEL, value, ModelVariant::from_fmi, "model", items)
}

/// The physical range of each parameter on its own; combinations are checked at initialization.
fn check_parameter(vr: u32, name: &str, v: f64) -> Result<(), Rejection> {
    let rule = match vr {
        vr::M_BEAM | vr::L | vr::EI | vr::A_1 | vr::A_2 => (v > 0.0, "finite and > 0"),
        vr::J_H | vr::M_PAYLOAD | vr::J_PAYLOAD => (v >= 0.0, "finite and >= 0"),
        _ => (true, "finite"),
    };
    if v.is_finite() && rule.0 {
        Ok(())
    } else {
        Err(Rejection::Error(format!(
            "parameter {name} = {v} must be {}",
            rule.1
        )))
    }
}

impl Model for FlexibleArm {
    fn interface(&self) -> &'static Interface {
        &INTERFACE
    }

    fn get_real(&mut self, vr: u32) -> Option<f64> {
        match vr {
            vr::TORQUE => Some(self.torque),
            _ => self.output(vr).or_else(|| self.parameter(vr).map(|p| *p)),
        }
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
        check_parameter(vr, name, value)
    }

    fn set_real(&mut self, vr: u32, value: f64) -> Result<(), Rejection> {
        self.check_real(vr, value)?;
        if vr == vr::TORQUE {
            self.torque = value;
            return Ok(());
        }
        match self.parameter(vr) {
            Some(p) => {
                *p = value;
                Ok(())
            }
            None => Err(Rejection::Error(format!(
                "value reference {vr} is not settable"
            ))),
        }
    }

    fn get_integer(&mut self, vr: u32) -> Option<i32> {
        (vr == vr::MODEL).then(|| self.variant.to_fmi())
    }

    fn check_integer(&self, vr: u32, value: i32) -> Result<(), Rejection> {
        variant_item(vr, value).map(|_| ())
    }

    fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), Rejection> {
        self.variant = variant_item(vr, value)?;
        Ok(())
    }

    fn is_initialized(&self) -> bool {
        self.running.is_some()
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        let dynamics = ArmDynamics::new(&self.params, self.variant).map_err(|e| e.0)?;
        let mut buf = [0.0; STATE_BUF];
        let y = self.state(&mut buf).to_vec();
        let solver = Dopri5::new(y.len());
        self.running = Some(Running {
            dynamics,
            y,
            solver,
        });
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64, tolerance: Tolerance) -> Result<(), StepStopped> {
        let Some(running) = self.running.as_mut() else {
            return Err(StepStopped {
                reached: t,
                why: "the arm was never initialized".into(),
            });
        };
        running.dynamics.torque = self.torque;
        running
            .solver
            .advance(&running.dynamics, &mut running.y, t, t + h, tolerance)
            .map_err(|e| StepStopped {
                reached: e.reached(),
                why: e.to_string(),
            })
    }

    fn clone_box(&self) -> Box<dyn Model> {
        Box::new(self.clone())
    }

    fn save(&self, w: &mut Writer) {
        let p = &self.params;
        for v in [
            p.j_h,
            p.m_beam,
            p.m_payload,
            p.j_payload,
            p.l,
            p.ei,
            self.theta_start,
            self.theta_dot_start,
            self.torque,
        ] {
            w.f64(v);
        }
        w.f64s(&p.a);
        w.i32(self.variant.to_fmi());
        match &self.running {
            None => w.u8(0),
            Some(r) => {
                w.u8(1);
                w.f64s(&r.y);
                w.f64(r.solver.h_next);
            }
        }
    }

    fn load(&mut self, r: &mut Reader) -> Result<(), ReadError> {
        let mut fresh = FlexibleArm::blank();
        let p = &mut fresh.params;
        for slot in [
            &mut p.j_h,
            &mut p.m_beam,
            &mut p.m_payload,
            &mut p.j_payload,
            &mut p.l,
            &mut p.ei,
        ] {
            *slot = r.f64()?;
        }
        fresh.theta_start = r.f64()?;
        fresh.theta_dot_start = r.f64()?;
        fresh.torque = r.f64()?;
        fresh.params.a = r.f64s_exact(2)?;
        fresh.variant = ModelVariant::from_fmi(r.i32()?)
            .ok_or_else(|| ReadError("unknown model variant".into()))?;
        match r.u8()? {
            0 => {}
            1 => {
                fresh
                    .exit_initialization()
                    .map_err(|e| ReadError(format!("parameters of the state: {e}")))?;
                let running = fresh.running.as_mut().unwrap();
                running.y = r.f64s_exact(running.y.len())?;
                running.solver.h_next = r.f64()?;
                if !running.y.iter().all(|v| v.is_finite())
                    || running.solver.h_next.is_nan()
                    || running.solver.h_next < 0.0
                {
                    return Err(ReadError("the state holds non-finite values".into()));
                }
            }
            other => return Err(ReadError(format!("unknown phase tag {other}"))),
        }
        *self = fresh;
        Ok(())
    }
}
