//! The model's graded validity rules (`Block::validity_rules`) as both FMI layers apply them:
//! a hard rule the state breaks refuses it, with the rule named and explained; a soft rule is
//! reported each time the state enters it, and the run goes on.

use crate::block::Block;

/// The hard rules the state `x` breaks, each named and explained, or None inside them.
pub fn hard_breach_message(block: &dyn Block, x: &[f64]) -> Option<String> {
    let hard = block.hard_breaches(x);
    if hard.is_empty() {
        return None;
    }
    let rules = block.validity_rules();
    let each: Vec<String> = hard
        .iter()
        .map(|r| format!("{} ({})", rules[r].name, block.explain_breach(r, x)))
        .collect();
    Some(format!("the hard validity limit {}", each.join("; ")))
}
