//! The logger: the test kit's Recorder, which also records breaches of the logger's contract.

use super::*;

/// The callbacks of one instance: the Recorder's, without a logger for `with_logger = false`.
pub(super) fn callbacks(log: &Recorder, with_logger: bool) -> Box<CallbackFunctions> {
    let mut cb = log.callbacks();
    if !with_logger {
        cb.logger = None;
    }
    Box::new(cb)
}

/// Asserts that the logger's contract held, and that every message came from the instance
/// `name` (when known: this recorder is that instance's componentEnvironment); returns the last
/// message, prints the messages when tracing, and clears the recorder.
pub(super) fn drain(log: &Recorder, name: Option<&str>, trace: bool) -> Option<String> {
    let violations = log.violations();
    assert!(
        violations.is_empty(),
        "FINDING: the logger was called against its contract: {violations:?}"
    );
    assert_eq!(
        Recorder::stray_calls(),
        0,
        "FINDING: the logger got a NULL or foreign componentEnvironment"
    );
    let entries = log.entries();
    for e in &entries {
        if trace {
            eprintln!("  [log {} {}] {}", e.status, e.category, e.message);
        }
        if let Some(name) = name {
            assert_eq!(
                e.instance, name,
                "FINDING: a message of another instance reached this instance's environment: {e:?}"
            );
        }
    }
    log.clear();
    entries.last().map(|e| e.message.clone())
}
