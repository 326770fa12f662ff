//! The Co-Simulation stepper of both FMI layers: the checks of a step's arguments against the
//! FMU's time (FMI 2.0 4.2.2, FMI 3.0 4.2.1: the communication point is the FMU's time; the step
//! ends later and finitely, and not past a defined stop time), and the step itself: the model's
//! f(x, u) integrated from tc to tc + h with the inputs held, by Dormand-Prince 5(4) with error
//! control (`integrator`; a cheaper 3(2) pair where the span is far below the step the error
//! allows), landing on tc + h exactly, and a state past a hard validity limit refused.

use super::validity::hard_breach_message;
use crate::block::Block;
use crate::integrator::{Dopri5, OdeSystem, Tolerance};

/// How far `currentCommunicationPoint` may differ from the FMU's time, relative to
/// max(1, |time|): room for a master that sums its steps while the FMU assigns tc + h.
pub const TIME_MATCH_TOLERANCE: f64 = 1e-9;

/// The model's f(x, u) as the integrator sees it.
pub struct Equations<'a>(pub &'a dyn Block);

impl OdeSystem for Equations<'_> {
    fn dim(&self) -> usize {
        self.0.interface().states.len()
    }

    #[inline]
    fn rhs(&self, y: &[f64], dy: &mut [f64]) {
        self.0.derivatives(y, dy)
    }
}

/// The end time of a step from `tc` by `h` for an FMU at `time`, or the broken rule.
#[inline]
pub fn step_end(tc: f64, h: f64, time: f64, stop: Option<f64>) -> Result<f64, String> {
    if !(h.is_finite() && h > 0.0) {
        return Err(refusal(StepRule::Size, tc, h, time, stop));
    }
    if !tc.is_finite() || (tc - time).abs() > TIME_MATCH_TOLERANCE * time.abs().max(1.0) {
        return Err(refusal(StepRule::Point, tc, h, time, stop));
    }
    let end = tc + h;
    if !(end.is_finite() && end > tc) {
        return Err(refusal(StepRule::Later, tc, h, time, stop));
    }
    if let Some(stop) = stop {
        if end > stop + TIME_MATCH_TOLERANCE * stop.abs().max(1.0) {
            return Err(refusal(StepRule::Stop, tc, h, time, Some(stop)));
        }
    }
    Ok(end)
}

/// The rule of `step_end` a step breaks.
enum StepRule {
    Size,
    Point,
    Later,
    Stop,
}

/// The message of a step `step_end` refuses, out of the path of every accepted step.
#[cold]
#[inline(never)]
fn refusal(rule: StepRule, tc: f64, h: f64, time: f64, stop: Option<f64>) -> String {
    match rule {
        StepRule::Size => format!("communicationStepSize = {h} must be finite and > 0"),
        StepRule::Point => format!(
            "currentCommunicationPoint = {tc} is not the FMU's time {time} (tc must be the time the last step ended at)"
        ),
        StepRule::Later => format!(
            "the step from tc = {tc} by h = {h} does not end at a finite later time"
        ),
        StepRule::Stop => format!(
            "the step to {} passes stopTime = {} (computing past a defined stopTime is an error)",
            tc + h,
            stop.unwrap_or(f64::NAN)
        ),
    }
}

/// How one step ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// x is the state at the end.
    Accepted,
    /// The state at the end breaks a hard validity limit (named in the message): x and the
    /// stepper are back where the step began.
    Refused(String),
    /// The integrator could not reach the end: x is the state at `reached`; `why` says what
    /// stopped it, `breach` which hard limit the state reached breaks, if any (an exploding
    /// state fails the integrator before it passes a limit).
    Stopped {
        reached: f64,
        why: String,
        breach: Option<String>,
    },
}

/// One Co-Simulation step of `block` from `tc` to `end` (from `step_end`); `x_start` (as long as
/// x) keeps the state at tc, so that a refused step goes back to it without allocating.
pub fn step(
    block: &dyn Block,
    solver: &mut Dopri5,
    x: &mut [f64],
    x_start: &mut [f64],
    span: (f64, f64),
    rtol: f64,
) -> Outcome {
    step_observed(block, solver, x, x_start, span, rtol, &mut |_| {})
}

/// `step`, with `accepted(t)` called at the end t of each accepted internal step of the
/// integrator (`Dopri5::advance_observed`): the same bits.
pub fn step_observed<A: FnMut(f64)>(
    block: &dyn Block,
    solver: &mut Dopri5,
    x: &mut [f64],
    x_start: &mut [f64],
    (tc, end): (f64, f64),
    rtol: f64,
    accepted: &mut A,
) -> Outcome {
    let tolerance = Tolerance::from_rtol(rtol);
    x_start.copy_from_slice(x);
    let h_start = solver.h_next;
    match solver.advance_observed(&Equations(block), x, tc, end, tolerance, accepted) {
        Ok(()) => match hard_breach_message(block, x) {
            Some(breach) => {
                x.copy_from_slice(x_start);
                solver.h_next = h_start;
                Outcome::Refused(breach)
            }
            None => Outcome::Accepted,
        },
        Err(stopped) => Outcome::Stopped {
            reached: stopped.reached(),
            why: stopped.to_string(),
            breach: hard_breach_message(block, x),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_end_accepts_a_step_from_the_time_and_refuses_each_broken_rule() {
        assert_eq!(step_end(1.0, 0.5, 1.0, None), Ok(1.5));
        assert_eq!(step_end(1.0 + 1e-12, 0.5, 1.0, Some(1.5)), Ok(1.5 + 1e-12));
        assert!(step_end(1.0, 0.0, 1.0, None).unwrap_err().contains("> 0"));
        assert!(step_end(1.0, f64::NAN, 1.0, None).is_err());
        assert!(step_end(1.1, 0.5, 1.0, None)
            .unwrap_err()
            .contains("not the FMU's time"));
        assert!(step_end(f64::MAX, f64::MAX, f64::MAX, None)
            .unwrap_err()
            .contains("finite later"));
        assert!(step_end(1.0, 0.6, 1.0, Some(1.5))
            .unwrap_err()
            .contains("stopTime"));
    }
}
