//! Instantiating the FlexibleArm FMU: the GUID and the fmuType checked, the logger's environment
//! and instance name, independent instances in threads.

use flexarm_fmu::interface::flexible_arm::{vr, INTERFACE};
use flexarm_fmu::test_kit::fmi2::*;

#[test]
fn a_wrong_guid_is_refused_with_a_reason() {
    assert!(Fmu::instantiate("{00000000-0000-0000-0000-000000000000}").is_none());
    let log: Box<Log> = Box::default();
    let cb = callbacks(&log);
    let c = fmi2Instantiate(
        c"x".as_ptr(),
        1,
        c"{bad}".as_ptr(),
        c"file:///".as_ptr(),
        &*cb,
        0,
        0,
    );
    assert!(c.is_null());
    let messages = log.entries();
    assert!(
        messages[0]
            .message
            .contains("fmuGUID {bad} matches no model"),
        "{messages:?}"
    );
}

#[test]
fn unknown_fmu_types_and_empty_names_are_refused() {
    assert!(Fmu::instantiate_with("test", 0, INTERFACE.guid).is_some());
    assert!(Fmu::instantiate_with("test", 2, INTERFACE.guid).is_none());
    assert!(Fmu::instantiate_with("", 1, INTERFACE.guid).is_none());
}

#[test]
fn the_logger_gets_the_component_environment_and_a_copied_instance_name() {
    // instantiate_with drops its CString of the name right after fmi2Instantiate, so the name
    // the logger gets can only be the FMU's own copy.
    let fmu = Fmu::instantiate_with("arm #7 (100% test)", 1, INTERFACE.guid).unwrap();
    // An error message can only have reached our Log through componentEnvironment.
    assert_eq!(fmu.set_real(vr::THETA, 1.0), ERROR);
    let log = fmu.log.entries();
    assert_eq!(log[0].status, ERROR);
    assert_eq!(log[0].category, "logStatusError");
    assert_eq!(log[0].instance, "arm #7 (100% test)");
    assert!(
        log[0].message.contains("theta is calculated by the FMU"),
        "{log:?}"
    );
    // Another instance says its own name.
    let other = Fmu::instantiate_with("second", 1, INTERFACE.guid).unwrap();
    assert_eq!(other.set_real(vr::THETA, 1.0), ERROR);
    assert_eq!(other.log.entries()[0].instance, "second");
}

#[test]
fn many_instances_in_threads_match_serial_runs() {
    let serial: Vec<Vec<f64>> = (0..4)
        .map(|k| {
            let fmu = Fmu::plant();
            fmu.initialize();
            fmu.run_torque(0.0, 1e-3, 300, move |t| k as f64 * (5.0 * t).sin());
            fmu.reals(INTERFACE.states)
        })
        .collect();
    let threads: Vec<_> = (0..4)
        .map(|k| {
            std::thread::spawn(move || {
                let fmu = Fmu::plant();
                fmu.initialize();
                fmu.run_torque(0.0, 1e-3, 300, move |t| k as f64 * (5.0 * t).sin());
                fmu.reals(INTERFACE.states)
            })
        })
        .collect();
    for (k, t) in threads.into_iter().enumerate() {
        assert_eq!(t.join().unwrap(), serial[k]);
    }
}
