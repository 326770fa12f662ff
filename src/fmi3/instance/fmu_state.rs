//! FMU states (FMI 3.0 2.2.7): snapshots of an instance by handle, n_modes included, and their
//! serialized form: versioned, little-endian, checksummed, and checked for consistency when
//! read back (`snapshot`, the same byte format as the FMI 2.0 layer's).

use super::{Clock, Core, Instance, Status};
use crate::block::Block;
use crate::byte_codec::{checksum, ReadError, Reader, Writer};
use crate::fmi3::state::{Func, State};

const STATE_MAGIC: &[u8; 4] = b"FX3S";
const STATE_FORMAT: u32 = 1;

pub(super) struct Snapshot {
    n: usize,
    n_pending: usize,
    block: Box<dyn Block>,
    clock: Clock,
    state: State,
    x: Vec<f64>,
    h_next: f64,
}

impl Instance {
    fn snapshot(&self) -> Snapshot {
        Snapshot {
            n: self.core.n,
            n_pending: self.n_pending,
            block: self.core.block.clone_box(),
            clock: self.clock,
            state: self.state,
            x: self.core.x.clone(),
            h_next: self.core.solver.h_next,
        }
    }

    fn unknown_handle(&mut self, f: Func, h: usize) -> Status {
        self.fail(
            f,
            &format!("FMUState {h:#x} was not made by this instance or was freed"),
        )
    }

    /// Stores a snapshot in the slot of `existing` (a non-NULL FMUState is overwritten, 2.2.7),
    /// else under a new handle: the address of the boxed snapshot, unique in the process.
    fn store(&mut self, f: Func, existing: Option<usize>, snap: Snapshot) -> Result<usize, Status> {
        match existing {
            Some(h) => match self.snapshots.get_mut(&h) {
                Some(slot) => {
                    **slot = snap;
                    Ok(h)
                }
                None => Err(self.unknown_handle(f, h)),
            },
            None => {
                let boxed = Box::new(snap);
                let h = &*boxed as *const Snapshot as usize;
                self.snapshots.insert(h, boxed);
                Ok(h)
            }
        }
    }

    pub fn get_fmu_state(&mut self, existing: Option<usize>) -> Result<usize, Status> {
        let snap = self.snapshot();
        self.store(Func::GetFMUState, existing, snap)
    }

    pub fn set_fmu_state(&mut self, handle: usize) -> Status {
        let Some(s) = self.snapshots.get(&handle) else {
            return self.unknown_handle(Func::SetFMUState, handle);
        };
        let model = s.block.clone_box();
        if s.n == self.core.n {
            self.core.replace_block(model);
        } else {
            self.core = Core::rebuild_with(self.iface, s.n, model);
        }
        let s = &self.snapshots[&handle];
        self.core.x.copy_from_slice(&s.x);
        self.core.solver.h_next = s.h_next;
        self.n_pending = s.n_pending;
        self.clock = s.clock;
        self.state = s.state;
        self.outside = false;
        Status::Ok
    }

    pub fn free_fmu_state(&mut self, handle: usize) -> Status {
        match self.snapshots.remove(&handle) {
            Some(_) => Status::Ok,
            None => self.unknown_handle(Func::FreeFMUState, handle),
        }
    }

    fn serialize(&self, s: &Snapshot) -> Vec<u8> {
        let mut w = Writer::default();
        w.bytes.extend_from_slice(STATE_MAGIC);
        w.u32(STATE_FORMAT);
        w.str(self.iface.instantiation_token);
        w.u32(s.n as u32);
        w.u32(s.n_pending as u32);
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
        w.f64s(&s.x);
        w.f64(s.h_next);
        s.block.save(&mut w);
        let sum = checksum(&w.bytes);
        w.u64(sum);
        w.bytes
    }

    pub fn serialized_bytes(&mut self, f: Func, handle: usize) -> Result<Vec<u8>, Status> {
        match self.snapshots.get(&handle) {
            Some(s) => Ok(self.serialize(s)),
            None => Err(self.unknown_handle(f, handle)),
        }
    }

    fn deserialize(&self, bytes: &[u8]) -> Result<Snapshot, ReadError> {
        if bytes.len() < STATE_MAGIC.len() + 8 || &bytes[..4] != STATE_MAGIC {
            return Err(ReadError(
                "not a flexarm-fmu FMI 3.0 state (bad magic)".into(),
            ));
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
        let token = r.str()?;
        if token != self.iface.instantiation_token {
            return Err(ReadError(format!(
                "the state is of the FMU {token}, this is {}",
                self.iface.instantiation_token
            )));
        }
        let (lo, hi) = self.iface.n_modes_range;
        let (n, n_pending) = (r.u32()? as usize, r.u32()? as usize);
        if !(lo..=hi).contains(&n) || !(lo..=hi).contains(&n_pending) {
            return Err(ReadError(format!(
                "n_modes = {n} (pending {n_pending}) is outside {lo}..{hi}"
            )));
        }
        let state =
            State::from_tag(r.u8()?).ok_or_else(|| ReadError("unknown machine state".into()))?;
        let core = Core::new(self.iface, n);
        let mut clock = Clock::new(core.variant);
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
        let x = r.f64s_exact(core.x.len())?;
        let h_next = r.f64()?;
        let mut model = (core.create)(core.variant);
        model.load(&mut r)?;
        if r.remaining() != 0 {
            return Err(ReadError(format!(
                "{} bytes left over after the state",
                r.remaining()
            )));
        }
        let stepping = matches!(
            state,
            State::EventMode | State::ContinuousTimeMode | State::StepMode
        );
        let before = matches!(
            state,
            State::Instantiated | State::ConfigurationMode | State::InitializationMode
        );
        let phase_ok = state == State::Terminated
            || (stepping && model.is_initialized())
            || (before && !model.is_initialized());
        if state == State::Fatal || !state.reachable(self.kind, self.event_mode) || !phase_ok {
            return Err(ReadError(format!(
                "machine state {} does not fit this instance or the model's state",
                state.name()
            )));
        }
        let times = [clock.time, clock.start_time, clock.last_successful_time];
        if !(times.iter().all(|t| t.is_finite()) && clock.tolerance > 0.0 && clock.tolerance < 1.0)
        {
            return Err(ReadError(
                "the state's time or tolerance is not valid".into(),
            ));
        }
        if !(x.iter().all(|v| v.is_finite()) && h_next >= 0.0) {
            return Err(ReadError(
                "the state's continuous states or step size are not valid".into(),
            ));
        }
        Ok(Snapshot {
            n,
            n_pending,
            block: model,
            clock,
            state,
            x,
            h_next,
        })
    }

    pub fn deserialize_fmu_state(
        &mut self,
        bytes: &[u8],
        existing: Option<usize>,
    ) -> Result<usize, Status> {
        match self.deserialize(bytes) {
            Ok(snap) => self.store(Func::DeserializeFMUState, existing, snap),
            Err(e) => Err(self.fail(Func::DeserializeFMUState, &e.0)),
        }
    }
}
