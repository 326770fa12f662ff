//! The one-link flexible arm: mode shapes, matrices, equations of motion. Safe Rust, no FMI.

pub mod dynamics;
pub mod frequency;
pub mod jacobian;
pub mod matrices;
pub mod mode_shapes;
pub mod params;

pub use dynamics::ArmDynamics;
pub use matrices::ArmMatrices;
pub use params::{ArmParams, ModelVariant, ParamError, PhysicsOptions};
