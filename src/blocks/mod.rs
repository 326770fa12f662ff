//! The FMUs this library implements, each a thin mapping of its modelDescription onto a model.

pub mod arm_controller;
mod clamped_hub;
pub mod flexible_arm;
mod options;

use crate::block::Block;
use crate::interface::Interface;

/// A model the shared library can instantiate, found by its GUID.
#[derive(Clone, Copy)]
pub struct Registered {
    pub interface: &'static Interface,
    pub create: fn(&'static Interface) -> Box<dyn Block>,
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
