//! The paper's controllers (section 3) as safe, FMI-agnostic Rust: an LQR/Riccati solver for the
//! fast control (20) and the computed-torque (2) and composite (17)-(20) laws.

pub mod care;
pub mod closed_loop;
pub mod composite;
pub mod eig;
pub mod law_gradient;
pub mod plant_terms;

pub use care::{care, lqr, CareError, Lqr};
pub use composite::{
    ArmMeasurement, CompositeDesign, ControlParams, DesignError, Reference, SingularPerturbation,
};
pub use plant_terms::{PlantTerms, QuasiSteadyError};
