//! The model's graded validity rules (`Block::validity_rules`) as both FMI layers apply them:
//! a hard rule the state breaks refuses it, with the rule named and explained; a soft rule is
//! reported each time the state enters it, and the run goes on.

use crate::block::{Block, Breaches, Severity};

/// The hard rules the state `x` breaks, each named and explained, or None inside them.
#[inline]
pub fn hard_breach_message(block: &dyn Block, x: &[f64]) -> Option<String> {
    let hard = block.hard_breaches(x);
    match hard.is_empty() {
        true => None,
        false => Some(hard_message(block, x, hard)),
    }
}

/// The message of `hard_breach_message`, out of the path of a state inside the limits.
#[cold]
#[inline(never)]
fn hard_message(block: &dyn Block, x: &[f64], hard: Breaches) -> String {
    let rules = block.validity_rules();
    let each: Vec<String> = hard
        .iter()
        .map(|r| format!("{} ({})", rules[r].name, block.explain_breach(r, x)))
        .collect();
    format!("the hard validity limit {}", each.join("; "))
}

/// The soft rules the state has entered and the rules it has left at an accepted point, as
/// messages naming each rule; `now` is the breach set to keep.
pub struct Change {
    pub entered: Vec<String>,
    pub left: Vec<String>,
    pub now: Breaches,
}

/// At an accepted point (a communication point, a completed integrator step) of the call named
/// `call`: what changed from `before` to `now`, the breach set the caller has found at the point
/// (`Block::breaches`, or `Block::breaches_inside_hard` where it has just refused a state past a
/// hard limit), or None (nothing allocated) when nothing did. A rule is reported when it enters
/// the set and again only after it has left it.
pub fn change_to(
    block: &dyn Block,
    t: f64,
    x: &[f64],
    before: Breaches,
    now: Breaches,
    call: &str,
) -> Option<Change> {
    if now == before {
        return None;
    }
    let rules = block.validity_rules();
    let entered = now
        .minus(before)
        .iter()
        .filter(|&r| rules[r].severity == Severity::Soft)
        .map(|r| {
            let (name, why) = (rules[r].name, block.explain_breach(r, x));
            format!("{call}: at t = {t}, the state entered the soft validity breach {name} (the run goes on): {why}")
        })
        .collect();
    let left = before
        .minus(now)
        .iter()
        .map(|r| {
            let name = rules[r].name;
            format!("{call}: at t = {t}, the state left the validity breach {name}")
        })
        .collect();
    Some(Change { entered, left, now })
}

/// The soft rules of `breached`, by name, for the message of a step that failed in them.
pub fn soft_names(block: &dyn Block, breached: Breaches) -> Option<String> {
    if breached.is_empty() {
        return None;
    }
    let rules = block.validity_rules();
    let names: Vec<&str> = breached.iter().map(|r| rules[r].name).collect();
    Some(names.join(", "))
}

/// Model Exchange's derivatives at a state past a hard limit are refused (a solver retries with
/// a smaller step, or stops). `discarded` keeps the hard rules last refused for, so that a
/// solver's retries are reported once while they last. None: the state is inside every hard
/// limit. Some(message): refuse; the message names the rules the first time, else it is None.
pub fn refuse_derivatives(
    block: &dyn Block,
    x: &[f64],
    discarded: &mut Breaches,
) -> Option<Option<String>> {
    let hard = block.hard_breaches(x);
    let new = !hard.minus(*discarded).is_empty();
    *discarded = hard;
    if hard.is_empty() {
        return None;
    }
    Some(new.then(|| hard_breach_message(block, x).unwrap_or_default()))
}
