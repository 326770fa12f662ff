//! FMU states (FMI 2.0 2.1.8): snapshots of an instance by handle, and their serialized form:
//! versioned, little-endian, checksummed, and checked for consistency when read back.

use super::{Clock, Instance, Status};
use crate::block::{Block, Breaches};
use crate::byte_codec::{checksum, ReadError, Reader, Writer};
use crate::fmi2::state::{Func, State};

const STATE_MAGIC: &[u8; 4] = b"FXAS";
/// 2: the continuous state and the stepper's proposed step belong to the layer; 3: the plant's
/// part carries the record of the energy the paper's equations create, the controller's the
/// plant options; 4: the controller's part carries the equations it designs on (`model`); 5: the
/// layer's part carries the validity breaches the state is in and why a step failed, the plant's
/// tip_deflection_limit and hub_clamped.
const STATE_FORMAT: u32 = 5;

/// Everything an FMU state holds: the model and the layer's own part.
pub(super) struct Snapshot {
    block: Box<dyn Block>,
    clock: Clock,
    state: State,
    x: Vec<f64>,
    h_next: f64,
    breached: Breaches,
    stopped: Option<String>,
}

impl Instance {
    fn snapshot(&self) -> Snapshot {
        Snapshot {
            block: self.block.clone_box(),
            clock: self.clock,
            state: self.state,
            x: self.x.clone(),
            h_next: self.solver.h_next,
            breached: self.breached,
            stopped: self.stopped.clone(),
        }
    }

    /// Stores a snapshot: in the slot of `existing` (fmi2GetFMUstate and fmi2DeSerializeFMUstate
    /// with a non-NULL state reuse it, 2.1.8), else under a new handle.
    fn store(&mut self, f: Func, existing: Option<usize>, snap: Snapshot) -> Result<usize, Status> {
        match existing {
            Some(h) => match self.snapshots.get_mut(&h) {
                Some(slot) => {
                    **slot = snap;
                    Ok(h)
                }
                None => Err(self.fail(
                    f,
                    &format!("FMUstate {h:#x} was not made by this instance or was freed"),
                )),
            },
            None => {
                let boxed = Box::new(snap);
                let h = &*boxed as *const Snapshot as usize;
                self.snapshots.insert(h, boxed);
                Ok(h)
            }
        }
    }

    /// fmi2GetFMUstate: a new handle, or `existing` overwritten.
    pub fn get_fmu_state(&mut self, existing: Option<usize>) -> Result<usize, Status> {
        let snap = self.snapshot();
        self.store(Func::GetFMUstate, existing, snap)
    }

    pub fn set_fmu_state(&mut self, handle: usize) -> Status {
        match self.snapshots.get(&handle) {
            Some(s) => {
                self.block = s.block.clone_box();
                self.clock = s.clock;
                self.state = s.state;
                self.x.copy_from_slice(&s.x);
                self.solver.h_next = s.h_next;
                self.stopped = s.stopped.clone();
                self.breached = s.breached;
                self.discarded = Breaches::NONE;
                Status::Ok
            }
            None => self.fail(
                Func::SetFMUstate,
                &format!("FMUstate {handle:#x} was not made by this instance or was freed"),
            ),
        }
    }

    pub fn free_fmu_state(&mut self, handle: usize) -> Status {
        if self.snapshots.remove(&handle).is_some() {
            Status::Ok
        } else {
            self.fail(
                Func::FreeFMUstate,
                &format!("FMUstate {handle:#x} was not made by this instance or was freed"),
            )
        }
    }

    fn serialize(&self, s: &Snapshot) -> Vec<u8> {
        let mut w = Writer::default();
        w.bytes.extend_from_slice(STATE_MAGIC);
        w.u32(STATE_FORMAT);
        w.str(self.interface.guid);
        w.u8(s.state.to_tag());
        let c = &s.clock;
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
        w.u8(c.experiment_set as u8);
        w.f64s(&s.x);
        w.f64(s.h_next);
        w.u32(s.breached.0);
        w.str(s.stopped.as_deref().unwrap_or(""));
        s.block.save(&mut w);
        let sum = checksum(&w.bytes);
        w.u64(sum);
        w.bytes
    }

    pub fn serialized_bytes(&mut self, f: Func, handle: usize) -> Result<Vec<u8>, Status> {
        match self.snapshots.get(&handle) {
            Some(s) => Ok(self.serialize(s)),
            None => Err(self.fail(
                f,
                &format!("FMUstate {handle:#x} was not made by this instance or was freed"),
            )),
        }
    }

    fn deserialize(&self, bytes: &[u8]) -> Result<Snapshot, ReadError> {
        if bytes.len() < STATE_MAGIC.len() + 8 || &bytes[..4] != STATE_MAGIC {
            return Err(ReadError("not a flexarm-fmu state (bad magic)".into()));
        }
        let (body, sum) = bytes.split_at(bytes.len() - 8);
        if checksum(body) != u64::from_le_bytes(sum.try_into().unwrap()) {
            return Err(ReadError(
                "checksum mismatch: the bytes are corrupted or truncated".into(),
            ));
        }
        let mut r = Reader::new(&body[4..]);
        let format = r.u32()?;
        if format != STATE_FORMAT {
            return Err(ReadError(format!(
                "state format {format}, this FMU reads {STATE_FORMAT}"
            )));
        }
        let guid = r.str()?;
        if guid != self.interface.guid {
            return Err(ReadError(format!(
                "the state is of the FMU {guid}, this is {}",
                self.interface.guid
            )));
        }
        let state =
            State::from_tag(r.u8()?).ok_or_else(|| ReadError("unknown machine state".into()))?;
        let mut clock = Clock::new(self.interface);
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
        clock.experiment_set = r.u8()? == 1;
        let x = r.f64s_exact(self.x.len())?;
        let h_next = r.f64()?;
        let breached = Breaches(r.u32()?);
        let stopped = Some(r.str()?).filter(|s| !s.is_empty());
        let mut model = (self.create)(self.interface);
        model.load(&mut r)?;
        if r.remaining() != 0 {
            return Err(ReadError(format!(
                "{} bytes left over after the state",
                r.remaining()
            )));
        }
        // The checksum only catches accidents: the contents must also make sense together.
        let stepping = matches!(
            state,
            State::EventMode
                | State::ContinuousTimeMode
                | State::StepComplete
                | State::StepFailed
                | State::Terminated
        );
        let foreign = !State::of(self.kind).contains(&state);
        // In Error the model may be in either phase (an error can come before or after
        // initialization), and fmi2GetFMUstate is allowed there.
        let phase_ok = state == State::Error || stepping == model.is_initialized();
        if state == State::Fatal || foreign || !phase_ok {
            return Err(ReadError(format!(
                "machine state {} does not fit the model's state",
                state.name()
            )));
        }
        let times = [clock.time, clock.start_time, clock.last_successful_time];
        let tolerance_ok = clock.tolerance > 0.0 && clock.tolerance < 1.0;
        if !(times.iter().all(|t| t.is_finite()) && tolerance_ok) {
            return Err(ReadError(
                "the state's time or tolerance is not valid".into(),
            ));
        }
        if !(x.iter().all(|v| v.is_finite()) && h_next >= 0.0) {
            return Err(ReadError(
                "the state's continuous states or step size are not valid".into(),
            ));
        }
        let rules = model.validity_rules().len();
        if breached.iter().any(|r| r >= rules) {
            return Err(ReadError(format!(
                "the state's validity breaches name a rule beyond the model's {rules}"
            )));
        }
        Ok(Snapshot {
            block: model,
            clock,
            state,
            x,
            h_next,
            breached,
            stopped,
        })
    }

    pub fn deserialize_fmu_state(
        &mut self,
        bytes: &[u8],
        existing: Option<usize>,
    ) -> Result<usize, Status> {
        match self.deserialize(bytes) {
            Ok(snap) => self.store(Func::DeSerializeFMUstate, existing, snap),
            Err(e) => Err(self.fail(Func::DeSerializeFMUstate, &e.0)),
        }
    }
}
