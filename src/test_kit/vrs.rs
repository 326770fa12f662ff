//! The value references the tests, the benchmark and the examples share, in one place: the
//! measurement coupling of the closed loop (what the controller measures, as the plant's outputs
//! and as the controller's inputs, in the same order), and look-up by name.

use crate::interface::{arm_controller as ac, flexible_arm as fa, Interface};

/// The variable `name` of this interface's value reference; panics naming the model where it
/// has none.
pub fn vr_of(interface: &Interface, name: &str) -> u32 {
    interface
        .by_name(name)
        .unwrap_or_else(|| panic!("{} has no variable {name}", interface.model_identifier))
        .vr
}

/// The measurement of an arm with `n` modes, in the order the controller's inputs are declared:
/// theta, theta_dot, delta[1..n], delta_dot[1..n].
pub fn measured_names(n: usize) -> Vec<String> {
    ["theta".to_string(), "theta_dot".to_string()]
        .into_iter()
        .chain((1..=n).map(|j| format!("delta[{j}]")))
        .chain((1..=n).map(|j| format!("delta_dot[{j}]")))
        .collect()
}

/// The coupling of a plant and a controller of the same number of modes, by name: (the plant's
/// outputs, the controller's inputs), element by element the same quantity.
pub fn measured(plant: &Interface, controller: &Interface) -> (Vec<u32>, Vec<u32>) {
    assert_eq!(
        plant.modes, controller.modes,
        "{} and {} assume different numbers of modes",
        plant.model_identifier, controller.model_identifier
    );
    let names = measured_names(plant.modes);
    (
        names.iter().map(|s| vr_of(plant, s)).collect(),
        names.iter().map(|s| vr_of(controller, s)).collect(),
    )
}

/// The measurement in the FMI 3.0 FMUs, by name: the same quantities, the modal ones as arrays of
/// n_modes elements.
pub const MEASURED_FMI3: [&str; 4] = ["theta", "theta_dot", "delta", "delta_dot"];

/// `measured` of the two-mode FMUs, as constants (the allocation-free loops use them).
pub const PLANT_MEASURED: [u32; 6] = [
    fa::vr::THETA,
    fa::vr::THETA_DOT,
    fa::vr::DELTA_1,
    fa::vr::DELTA_2,
    fa::vr::DELTA_DOT_1,
    fa::vr::DELTA_DOT_2,
];
pub const CONTROLLER_MEASURED: [u32; 6] = [
    ac::vr::THETA,
    ac::vr::THETA_DOT,
    ac::vr::DELTA_1,
    ac::vr::DELTA_2,
    ac::vr::DELTA_DOT_1,
    ac::vr::DELTA_DOT_2,
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interface::{Causality, ARM_CONTROLLER_MODES, FLEXIBLE_ARM_MODES};

    #[test]
    fn the_constant_coupling_is_the_coupling_by_name() {
        let (p, c) = measured(&fa::INTERFACE, &ac::INTERFACE);
        assert_eq!(p, PLANT_MEASURED);
        assert_eq!(c, CONTROLLER_MEASURED);
    }

    /// Every measured quantity is a plant output and a controller input, and the controller has
    /// no other Real input but its references: the list misses nothing.
    #[test]
    fn the_coupling_is_every_measured_input_of_the_controller_for_every_n() {
        for n in 1..=8 {
            let (pi, ci) = (FLEXIBLE_ARM_MODES[n - 1], ARM_CONTROLLER_MODES[n - 1]);
            let (p, c) = measured(pi, ci);
            assert_eq!(p.len(), 2 * (n + 1));
            for vr in &p {
                let v = pi.variables.iter().find(|v| v.vr == *vr).unwrap();
                assert_eq!(v.causality, Causality::Output, "{}", v.name);
            }
            let mut inputs: Vec<&str> = ci
                .variables
                .iter()
                .filter(|v| v.causality == Causality::Input && !c.contains(&v.vr))
                .map(|v| v.name)
                .collect();
            inputs.sort();
            assert!(
                inputs.iter().all(|name| name.contains("ref")),
                "N = {n}: controller inputs outside the coupling: {inputs:?}"
            );
        }
    }

    /// The FMI 3.0 measurement: plant outputs and controller inputs, and, with the references,
    /// every Float64 input of the controller.
    #[test]
    fn the_fmi3_coupling_is_every_measured_input_of_the_controller() {
        use crate::fmi3::interface::{
            Fmi3Causality, Fmi3Type, ARM_CONTROLLER_FMI3, FLEXIBLE_ARM_FMI3,
        };
        for name in MEASURED_FMI3 {
            let p = FLEXIBLE_ARM_FMI3.by_name(name).unwrap();
            let c = ARM_CONTROLLER_FMI3.by_name(name).unwrap();
            assert_eq!(
                (p.causality, c.causality),
                (Fmi3Causality::Output, Fmi3Causality::Input),
                "{name}"
            );
            assert_eq!(p.pattern.is_some(), c.pattern.is_some(), "{name}");
        }
        let others: Vec<&str> = ARM_CONTROLLER_FMI3
            .variables
            .iter()
            .filter(|v| v.causality == Fmi3Causality::Input && v.ty == Fmi3Type::Float64)
            .map(|v| v.name)
            .filter(|name| !MEASURED_FMI3.contains(name))
            .collect();
        assert!(
            others.iter().all(|name| name.contains("ref")),
            "controller inputs outside the coupling: {others:?}"
        );
    }
}
