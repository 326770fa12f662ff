//! The FMUs this library implements, each a thin mapping of its modelDescription onto a model.

pub mod arm_controller;
pub mod flexible_arm;

use crate::arm::frequency::payload_eigenvalues;
use crate::arm::ArmParams;
use crate::interface::Interface;
use crate::model::{option_item, Model, Rejection};

/// A model the shared library can instantiate, found by its GUID.
#[derive(Clone, Copy)]
pub struct Registered {
    pub interface: &'static Interface,
    pub create: fn(&'static Interface) -> Box<dyn Model>,
}

/// The two FMUs of `fmus/` (two modes each), the plant first.
pub static REGISTRY: &[Registered] = &[
    Registered {
        interface: &crate::interface::flexible_arm::INTERFACE,
        create: flexible_arm::FlexibleArm::create,
    },
    Registered {
        interface: &crate::interface::arm_controller::INTERFACE,
        create: arm_controller::ArmController::create,
    },
];

/// The plant and the controller with `n` modes (1 to 8), as `package --modes n` ships them.
pub fn with_modes(n: usize) -> Option<[Registered; 2]> {
    use crate::interface::{ARM_CONTROLLER_MODES, FLEXIBLE_ARM_MODES};
    let i = n.checked_sub(1)?;
    Some([
        Registered {
            interface: FLEXIBLE_ARM_MODES.get(i)?,
            create: flexible_arm::FlexibleArm::create,
        },
        Registered {
            interface: ARM_CONTROLLER_MODES.get(i)?,
            create: arm_controller::ArmController::create,
        },
    ])
}

/// Every model this binary implements: the default two and each mode count's pair.
pub fn all() -> impl Iterator<Item = Registered> {
    let variants = (1..=crate::interface::FLEXIBLE_ARM_MODES.len())
        .flat_map(|n| with_modes(n).into_iter().flatten());
    REGISTRY.iter().copied().chain(variants)
}

pub fn by_guid(guid: &str) -> Option<Registered> {
    all().find(|r| r.interface.guid == guid)
}

// The plant options both FMUs declare, under the same names and rules.

/// `mode_shapes` (reference `own` in its FMU): 1 = given, 2 = payload (true).
pub(crate) fn mode_shapes_item(vr: u32, own: u32, value: i32) -> Result<bool, Rejection> {
    let parse = |v: i32| match v {
        1 => Some(false),
        2 => Some(true),
        _ => None,
    };
    option_item(
        vr,
        own,
        value,
        parse,
        "mode_shapes",
        "1 = given, 2 = payload",
    )
}

/// The arm's parameters with the mode eigenvalues `mode_shapes` selects: `a` as set, or the
/// clamped-free beam's roots with the tip mass and inertia set.
pub(crate) fn with_mode_shapes(params: &ArmParams, payload: bool) -> ArmParams {
    let mut params = params.clone();
    if payload {
        params.a = payload_eigenvalues(&params, params.a.len());
    }
    params
}

/// The rule of a Real plant option (`g`, `zeta[j]`), or None for another name.
pub(crate) fn check_option(name: &str, value: f64) -> Option<Result<(), Rejection>> {
    let rule = match name {
        "g" if value.is_finite() => return Some(Ok(())),
        "g" => "must be finite",
        _ if name.starts_with("zeta[") && value.is_finite() && value >= 0.0 => return Some(Ok(())),
        _ if name.starts_with("zeta[") => "must be finite and >= 0",
        _ => return None,
    };
    Some(Err(Rejection::Error(format!(
        "parameter {name} = {value} {rule}"
    ))))
}
