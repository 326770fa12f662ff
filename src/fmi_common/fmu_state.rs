//! FMU states as both layers keep them: snapshots by handle (the address of the boxed snapshot,
//! so no two live states of any instances in the process share one), and the framing of their
//! serialized form: magic, format number, body, checksum; the clock's part of the body; the
//! consistency checks of the layer's part when read back. Each layer writes its own body.

use super::Clock;
use crate::block::{Block, Breaches};
use crate::byte_codec::{checksum, ReadError, Reader, Writer};
use std::collections::HashMap;

/// The snapshots of one instance by handle.
pub struct Handles<S> {
    by_handle: HashMap<usize, Box<S>>,
}

impl<S> Default for Handles<S> {
    fn default() -> Self {
        Handles {
            by_handle: HashMap::new(),
        }
    }
}

impl<S> Handles<S> {
    /// Stores a snapshot in the slot of `existing` (a non-NULL state passed to Get or
    /// Deserialize is overwritten: FMI 2.0 2.1.8, FMI 3.0 2.2.7), else under a new handle.
    /// Err(handle): `existing` is not one of these.
    pub fn store(&mut self, existing: Option<usize>, snap: S) -> Result<usize, usize> {
        match existing {
            Some(h) => match self.by_handle.get_mut(&h) {
                Some(slot) => {
                    **slot = snap;
                    Ok(h)
                }
                None => Err(h),
            },
            None => {
                let boxed = Box::new(snap);
                let h = &*boxed as *const S as usize;
                self.by_handle.insert(h, boxed);
                Ok(h)
            }
        }
    }

    pub fn get(&self, handle: usize) -> Option<&S> {
        self.by_handle.get(&handle).map(|b| &**b)
    }

    /// Whether `handle` was one of these (and is now freed).
    pub fn free(&mut self, handle: usize) -> bool {
        self.by_handle.remove(&handle).is_some()
    }
}

/// The message for a handle that is not one of an instance's (`what`: the standard's name,
/// FMUstate or FMUState).
pub fn unknown_handle(what: &str, handle: usize) -> String {
    format!("{what} {handle:#x} was not made by this instance or was freed")
}

/// A serialized state: `magic`, `format`, the body `fill` writes, and a checksum of it all.
pub fn frame(magic: &[u8; 4], format: u32, fill: impl FnOnce(&mut Writer)) -> Vec<u8> {
    let mut w = Writer::default();
    w.bytes.extend_from_slice(magic);
    w.u32(format);
    fill(&mut w);
    let sum = checksum(&w.bytes);
    w.u64(sum);
    w.bytes
}

/// The body of a serialized state, after its magic, checksum and format are checked
/// (`what` names the kind of state in the bad-magic message).
pub fn unframe<'a>(
    bytes: &'a [u8],
    magic: &[u8; 4],
    format: u32,
    what: &str,
) -> Result<Reader<'a>, ReadError> {
    if bytes.len() < magic.len() + 8 || &bytes[..4] != magic {
        return Err(ReadError(format!("not a {what} (bad magic)")));
    }
    let (body, sum) = bytes.split_at(bytes.len() - 8);
    if checksum(body) != u64::from_le_bytes(sum.try_into().unwrap()) {
        return Err(ReadError(
            "checksum mismatch: the bytes are corrupted or truncated".into(),
        ));
    }
    let mut r = Reader::new(&body[4..]);
    let found = r.u32()?;
    if found != format {
        return Err(ReadError(format!(
            "state format {found}, this FMU reads {format}"
        )));
    }
    Ok(r)
}

pub fn write_clock(w: &mut Writer, c: &Clock) {
    for v in [
        c.time,
        c.start_time,
        c.stop_time.unwrap_or(f64::NAN),
        c.tolerance,
        c.last_successful_time,
    ] {
        w.f64(v);
    }
    w.u8(c.stop_time.is_some() as u8);
}

pub fn read_clock(r: &mut Reader, default_tolerance: f64) -> Result<Clock, ReadError> {
    let mut clock = Clock::new(default_tolerance);
    clock.time = r.f64()?;
    clock.start_time = r.f64()?;
    let stop = r.f64()?;
    clock.tolerance = r.f64()?;
    clock.last_successful_time = r.f64()?;
    clock.stop_time = (r.u8()? == 1).then_some(stop);
    if clock
        .stop_time
        .is_some_and(|stop| !(stop.is_finite() && stop >= clock.start_time))
    {
        return Err(ReadError(
            "the state's stop time is not a finite time after its start".into(),
        ));
    }
    Ok(clock)
}

/// Nothing may follow the model's part.
pub fn check_consumed(r: &Reader) -> Result<(), ReadError> {
    match r.remaining() {
        0 => Ok(()),
        n => Err(ReadError(format!("{n} bytes left over after the state"))),
    }
}

/// The checks of the layer's part that do not depend on the standard: times, tolerance, the
/// continuous states and the stepper's proposed step.
pub fn check_layer_part(clock: &Clock, x: &[f64], h_next: f64) -> Result<(), ReadError> {
    let times = [clock.time, clock.start_time, clock.last_successful_time];
    if !(times.iter().all(|t| t.is_finite()) && clock.tolerance > 0.0 && clock.tolerance < 1.0) {
        return Err(ReadError(
            "the state's time or tolerance is not valid".into(),
        ));
    }
    if !(x.iter().all(|v| v.is_finite()) && h_next >= 0.0) {
        return Err(ReadError(
            "the state's continuous states or step size are not valid".into(),
        ));
    }
    Ok(())
}

/// The breaches a state says it is in must be rules of its model.
pub fn check_breaches(block: &dyn Block, breached: Breaches) -> Result<(), ReadError> {
    let rules = block.validity_rules().len();
    if breached.iter().any(|r| r >= rules) {
        return Err(ReadError(format!(
            "the state's validity breaches name a rule beyond the model's {rules}"
        )));
    }
    Ok(())
}
