//! FMU states (FMI 3.0 2.2.7): snapshots of an instance by handle, n_modes included, and their
//! serialized form: versioned, little-endian, checksummed, and checked for consistency when
//! read back (the framing, the clock's part and the layer's checks are the FMI 2.0 layer's:
//! `fmi_common::fmu_state`).

use super::{Clock, Core, Instance, Status};
use crate::block::{Block, Breaches};
use crate::byte_codec::ReadError;
use crate::fmi3::state::{Func, State};
use crate::fmi_common::fmu_state::{
    check_breaches, check_consumed, check_layer_part, frame, read_clock, unframe, unknown_handle,
    write_clock,
};

const STATE_MAGIC: &[u8; 4] = b"FX3S";
/// 2: the layer's part carries the validity breaches the state is in.
const STATE_FORMAT: u32 = 2;

pub(super) struct Snapshot {
    n: usize,
    n_pending: usize,
    block: Box<dyn Block>,
    clock: Clock,
    state: State,
    x: Vec<f64>,
    h_next: f64,
    breached: Breaches,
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
            breached: self.breached,
        }
    }

    fn unknown_handle(&mut self, f: Func, h: usize) -> Status {
        self.fail(f, &unknown_handle("FMUState", h))
    }

    /// Stores a snapshot in the slot of `existing` (a non-NULL FMUState is overwritten, 2.2.7),
    /// else under a new handle.
    fn store(&mut self, f: Func, existing: Option<usize>, snap: Snapshot) -> Result<usize, Status> {
        self.snapshots
            .store(existing, snap)
            .map_err(|h| self.unknown_handle(f, h))
    }

    pub fn get_fmu_state(&mut self, existing: Option<usize>) -> Result<usize, Status> {
        let snap = self.snapshot();
        self.store(Func::GetFMUState, existing, snap)
    }

    pub fn set_fmu_state(&mut self, handle: usize) -> Status {
        let Some(s) = self.snapshots.get(handle) else {
            return self.unknown_handle(Func::SetFMUState, handle);
        };
        let model = s.block.clone_box();
        if s.n == self.core.n {
            self.core.replace_block(model);
        } else {
            self.core = Core::rebuild_with(self.iface, s.n, model);
        }
        let Some(s) = self.snapshots.get(handle) else {
            return self.unknown_handle(Func::SetFMUState, handle);
        };
        self.core.x.copy_from_slice(&s.x);
        self.core.solver.h_next = s.h_next;
        self.n_pending = s.n_pending;
        self.clock = s.clock;
        self.state = s.state;
        self.breached = s.breached;
        self.discarded = Breaches::NONE;
        // The importer has set the time back: intermediate updates start again from it.
        self.finished_until = f64::NEG_INFINITY;
        Status::Ok
    }

    pub fn free_fmu_state(&mut self, handle: usize) -> Status {
        if self.snapshots.free(handle) {
            Status::Ok
        } else {
            self.unknown_handle(Func::FreeFMUState, handle)
        }
    }

    fn serialize(&self, s: &Snapshot) -> Vec<u8> {
        frame(STATE_MAGIC, STATE_FORMAT, |w| {
            w.str(self.iface.instantiation_token);
            w.u32(s.n as u32);
            w.u32(s.n_pending as u32);
            w.u8(s.state.to_tag());
            write_clock(w, &s.clock);
            w.f64s(&s.x);
            w.f64(s.h_next);
            w.u32(s.breached.0);
            s.block.save(w);
        })
    }

    pub fn serialized_bytes(&mut self, f: Func, handle: usize) -> Result<Vec<u8>, Status> {
        match self.snapshots.get(handle) {
            Some(s) => Ok(self.serialize(s)),
            None => Err(self.unknown_handle(f, handle)),
        }
    }

    fn deserialize(&self, bytes: &[u8]) -> Result<Snapshot, ReadError> {
        let mut r = unframe(
            bytes,
            STATE_MAGIC,
            STATE_FORMAT,
            "flexarm-fmu FMI 3.0 state",
        )?;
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
        let clock = read_clock(&mut r, core.variant.default_tolerance)?;
        let x = r.f64s_exact(core.x.len())?;
        let h_next = r.f64()?;
        let breached = Breaches(r.u32()?);
        let mut model = (core.create)(core.variant);
        model.load(&mut r)?;
        check_consumed(&r)?;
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
        check_layer_part(&clock, &x, h_next)?;
        check_breaches(model.as_ref(), breached)?;
        Ok(Snapshot {
            n,
            n_pending,
            block: model,
            clock,
            state,
            x,
            h_next,
            breached,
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
