//! FMU states (FMI 2.0 2.1.8): snapshots of an instance by handle, and their serialized form:
//! versioned, little-endian, checksummed (`fmi_common::fmu_state`), and checked for
//! consistency when read back.

use super::{Clock, Instance, Status};
use crate::block::{Block, Breaches};
use crate::byte_codec::ReadError;
use crate::fmi2::state::{Func, State};
use crate::fmi_common::fmu_state::{
    check_breaches, check_consumed, check_layer_part, frame, read_clock, unframe, unknown_handle,
    write_clock,
};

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
    experiment_set: bool,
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
            experiment_set: self.experiment_set,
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
        self.snapshots
            .store(existing, snap)
            .map_err(|h| self.fail(f, &unknown_handle("FMUstate", h)))
    }

    /// fmi2GetFMUstate: a new handle, or `existing` overwritten.
    pub fn get_fmu_state(&mut self, existing: Option<usize>) -> Result<usize, Status> {
        let snap = self.snapshot();
        self.store(Func::GetFMUstate, existing, snap)
    }

    pub fn set_fmu_state(&mut self, handle: usize) -> Status {
        match self.snapshots.get(handle) {
            Some(s) => {
                self.block = s.block.clone_box();
                self.clock = s.clock;
                self.experiment_set = s.experiment_set;
                self.state = s.state;
                self.x.copy_from_slice(&s.x);
                self.solver.h_next = s.h_next;
                self.stopped = s.stopped.clone();
                self.breached = s.breached;
                self.discarded = Breaches::NONE;
                Status::Ok
            }
            None => self.fail(Func::SetFMUstate, &unknown_handle("FMUstate", handle)),
        }
    }

    pub fn free_fmu_state(&mut self, handle: usize) -> Status {
        if self.snapshots.free(handle) {
            Status::Ok
        } else {
            self.fail(Func::FreeFMUstate, &unknown_handle("FMUstate", handle))
        }
    }

    fn serialize(&self, s: &Snapshot) -> Vec<u8> {
        frame(STATE_MAGIC, STATE_FORMAT, |w| {
            w.str(self.interface.guid);
            w.u8(s.state.to_tag());
            write_clock(w, &s.clock);
            w.u8(s.experiment_set as u8);
            w.f64s(&s.x);
            w.f64(s.h_next);
            w.u32(s.breached.0);
            w.str(s.stopped.as_deref().unwrap_or(""));
            s.block.save(w);
        })
    }

    pub fn serialized_bytes(&mut self, f: Func, handle: usize) -> Result<Vec<u8>, Status> {
        match self.snapshots.get(handle) {
            Some(s) => Ok(self.serialize(s)),
            None => Err(self.fail(f, &unknown_handle("FMUstate", handle))),
        }
    }

    fn deserialize(&self, bytes: &[u8]) -> Result<Snapshot, ReadError> {
        let mut r = unframe(bytes, STATE_MAGIC, STATE_FORMAT, "flexarm-fmu state")?;
        let guid = r.str()?;
        if guid != self.interface.guid {
            return Err(ReadError(format!(
                "the state is of the FMU {guid}, this is {}",
                self.interface.guid
            )));
        }
        let state =
            State::from_tag(r.u8()?).ok_or_else(|| ReadError("unknown machine state".into()))?;
        let clock = read_clock(&mut r, self.interface.default_tolerance)?;
        let experiment_set = r.u8()? == 1;
        let x = r.f64s_exact(self.x.len())?;
        let h_next = r.f64()?;
        let breached = Breaches(r.u32()?);
        let stopped = Some(r.str()?).filter(|s| !s.is_empty());
        let mut model = (self.create)(self.interface);
        model.load(&mut r)?;
        check_consumed(&r)?;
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
        check_layer_part(&clock, &x, h_next)?;
        check_breaches(model.as_ref(), breached)?;
        Ok(Snapshot {
            block: model,
            clock,
            experiment_set,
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
