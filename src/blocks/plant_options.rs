//! The plant options both FMUs declare under the same names, rules and defaults (`g`, `zeta[j]`,
//! `geometric_stiffening`, `mode_shapes`): the plant integrates them, the controller's design and
//! laws follow them. Held, checked, set and saved here once.

use crate::arm::frequency::payload_eigenvalues;
use crate::arm::{ArmMatrices, ArmParams, ModelVariant, PhysicsOptions};
use crate::block::{option_item, Rejection};
use crate::byte_codec::{ReadError, Reader, Writer};
use crate::interface::indexed;

/// The arm both FMUs describe for one parameter set: the parameters with the mode eigenvalues in
/// use, the matrices, and the frequencies of the equations `model` selects. The plant integrates
/// these matrices and reports these frequencies; the controller designs on the same ones.
#[derive(Debug, Clone)]
pub(crate) struct ShapedArm {
    pub params: ArmParams,
    pub mats: ArmMatrices,
    /// Hub held, eig(K, Mee), and hub free about rest (the rigid-body zero dropped).
    pub omega_clamped: Vec<f64>,
    pub omega_free: Vec<f64>,
}

#[derive(Debug, Clone)]
pub(crate) struct PlantOptions {
    /// Geometric stiffening, modal damping (one ratio per mode) and gravity.
    pub physics: PhysicsOptions,
    /// `mode_shapes` = payload: the a_j from the frequency equation, not the `a[j]` set.
    pub payload_modes: bool,
    /// `hub_clamped` (the plant's alone): theta and theta_dot held, the beam on a clamped root.
    pub hub_clamped: bool,
}

impl PlantOptions {
    /// All off, for an arm of `modes` modes.
    pub fn new(modes: usize) -> Self {
        PlantOptions {
            physics: PhysicsOptions {
                zeta: vec![0.0; modes],
                ..PhysicsOptions::default()
            },
            payload_modes: false,
            hub_clamped: false,
        }
    }

    /// Whether `name` is one of the Real options (`g`, `zeta[j]`).
    pub fn declares(name: &str) -> bool {
        name == "g" || name.starts_with("zeta[")
    }

    /// The Real option of this name (`g`, `zeta[j]`), None for another name.
    pub fn real_mut(&mut self, name: &str) -> Option<&mut f64> {
        match (name, indexed(name)) {
            ("g", _) => Some(&mut self.physics.g),
            (_, Some(("zeta", j))) => self.physics.zeta.get_mut(j),
            _ => None,
        }
    }

    /// The rule of the Real option of this name, None for another name.
    pub fn check_real(name: &str, value: f64) -> Option<Result<(), Rejection>> {
        let (ok, rule) = match name {
            "g" => (value.is_finite(), "must be finite"),
            _ if Self::declares(name) => {
                (value.is_finite() && value >= 0.0, "must be finite and >= 0")
            }
            _ => return None,
        };
        if ok {
            return Some(Ok(()));
        }
        Some(Err(Rejection::Error(format!(
            "parameter {name} = {value} {rule}"
        ))))
    }

    /// `mode_shapes` as its FMI value: 1 = given, 2 = payload.
    pub fn mode_shapes(&self) -> i32 {
        1 + self.payload_modes as i32
    }

    /// `value` checked as `mode_shapes` (reference `own` in its FMU); `vr` is the one set.
    pub fn parse_mode_shapes(vr: u32, own: u32, value: i32) -> Result<bool, Rejection> {
        let parse = |v: i32| match v {
            1 => Some(false),
            2 => Some(true),
            _ => None,
        };
        let items = "1 = given, 2 = payload";
        option_item(vr, own, value, parse, "mode_shapes", items)
    }

    /// `geometric_stiffening` (reference `own`), the one Boolean of both FMUs.
    pub fn boolean(&self, vr: u32, own: u32) -> Option<bool> {
        (vr == own).then_some(self.physics.geometric_stiffening)
    }

    pub fn set_boolean(&mut self, vr: u32, own: u32, value: bool) -> Result<(), Rejection> {
        if vr != own {
            return Err(Rejection::Error(format!(
                "value reference {vr} is not settable"
            )));
        }
        self.physics.geometric_stiffening = value;
        Ok(())
    }

    /// The arm's parameters with the mode eigenvalues `mode_shapes` selects: `a` as set, or the
    /// clamped-free beam's roots with the tip mass and inertia set.
    pub fn shaped(&self, params: &ArmParams) -> ArmParams {
        let mut params = params.clone();
        if self.payload_modes {
            params.a = payload_eigenvalues(&params, params.a.len());
        }
        params
    }

    /// The arm of these parameters under these options and `variant` (the paper's equations
    /// keep K's diagonal, the full model all of K); why not, naming the rule.
    pub fn arm(&self, params: &ArmParams, variant: ModelVariant) -> Result<ShapedArm, String> {
        params.validate().map_err(|e| e.0)?;
        let params = self.shaped(params);
        let mats = ArmMatrices::new(&params);
        mats.check_positive_definite().map_err(|e| e.0)?;
        let diagonal = variant == ModelVariant::Paper;
        Ok(ShapedArm {
            omega_free: mats.free_frequencies(diagonal)[1..].to_vec(),
            omega_clamped: mats.clamped_frequencies(diagonal),
            params,
            mats,
        })
    }

    pub fn save(&self, w: &mut Writer) {
        w.u8(self.physics.geometric_stiffening as u8);
        w.f64(self.physics.g);
        w.f64s(&self.physics.zeta);
        w.u8(self.payload_modes as u8);
        w.u8(self.hub_clamped as u8);
    }

    pub fn load(r: &mut Reader, modes: usize) -> Result<Self, ReadError> {
        let geometric_stiffening = flag(r, "geometric_stiffening")?;
        let (g, zeta) = (r.f64()?, r.f64s_exact(modes)?);
        let options = PlantOptions {
            physics: PhysicsOptions {
                geometric_stiffening,
                zeta,
                g,
            },
            payload_modes: flag(r, "mode_shapes")?,
            hub_clamped: flag(r, "hub_clamped")?,
        };
        options
            .physics
            .validate(modes)
            .map_err(|e| ReadError(format!("options of the state: {}", e.0)))?;
        Ok(options)
    }
}

fn flag(r: &mut Reader, name: &str) -> Result<bool, ReadError> {
    match r.u8()? {
        0 => Ok(false),
        1 => Ok(true),
        other => Err(ReadError(format!("{name} tag {other}"))),
    }
}
