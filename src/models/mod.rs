//! The FMUs this library implements, each a thin mapping of its modelDescription onto a model.

pub mod arm_controller;
pub mod flexible_arm;

use crate::interface::Interface;
use crate::model::Model;

/// A model the shared library can instantiate, found by its GUID.
pub struct Registered {
    pub interface: &'static Interface,
    pub create: fn() -> Box<dyn Model>,
}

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

pub fn by_guid(guid: &str) -> Option<&'static Registered> {
    REGISTRY.iter().find(|r| r.interface.guid == guid)
}
