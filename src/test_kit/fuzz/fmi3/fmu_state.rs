//! FMU states: get, set, free, serialize and deserialize, with live, freed and foreign handles
//! and fuzzed bytes.

use super::*;

impl World {
    /// A handle: mostly one of this instance's, else one of another instance, a stale one, NULL
    /// or a made-up address (the FMU looks handles up, it never dereferences them).
    fn handle(&self, b: &mut Bytes, i: usize) -> x::Fmi3FMUState {
        let own = self.slots[i].as_ref().map_or(&[][..], |s| &s.states[..]);
        match b.u8() % 8 {
            0..=4 if !own.is_empty() => own[b.below(own.len())],
            5 => {
                let others: Vec<x::Fmi3FMUState> = self
                    .slots
                    .iter()
                    .flatten()
                    .flat_map(|s| s.states.iter().copied())
                    .collect();
                if others.is_empty() {
                    null_mut()
                } else {
                    others[b.below(others.len())]
                }
            }
            6 if !self.stale.is_empty() => self.stale[b.below(self.stale.len())],
            7 => 0x1000 as x::Fmi3FMUState,
            _ => null_mut(),
        }
    }

    pub(super) fn get_state(&mut self, b: &mut Bytes, i: usize) {
        let reuse = b.u8() % 4 == 0;
        let mut h = if reuse { self.handle(b, i) } else { null_mut() };
        let before = h;
        let s = x::fmi3GetFMUState(self.component(i), &mut h);
        if self.check(i, "fmi3GetFMUState", s) == OK {
            assert!(
                !h.is_null(),
                "FINDING: fmi3GetFMUState OK with a NULL state"
            );
            if let Some(slot) = self.slots[i].as_mut() {
                if before.is_null() || !slot.states.contains(&h) {
                    slot.states.push(h);
                }
            }
        }
    }

    pub(super) fn set_or_free_state(&mut self, b: &mut Bytes, i: usize) {
        let mut h = self.handle(b, i);
        let c = self.component(i);
        if b.bool() {
            let s = x::fmi3SetFMUState(c, h);
            self.check(i, "fmi3SetFMUState", s);
            return;
        }
        let was = h;
        let s = x::fmi3FreeFMUState(c, &mut h);
        if self.check(i, "fmi3FreeFMUState", s) == OK {
            if let Some(slot) = self.slots[i].as_mut() {
                if let Some(k) = slot.states.iter().position(|&x| x == was) {
                    slot.states.remove(k);
                    self.stale.push(was);
                }
            }
        }
    }

    pub(super) fn serialize(&mut self, b: &mut Bytes, i: usize) {
        let h = self.handle(b, i);
        let c = self.component(i);
        let mut size = usize::MAX;
        let s = x::fmi3SerializedFMUStateSize(c, h, &mut size);
        if self.check(i, "fmi3SerializedFMUStateSize", s) != OK {
            return;
        }
        assert!(
            size < 1 << 20,
            "FINDING: a serialized FMU state of {size} bytes"
        );
        let n = match b.u8() % 8 {
            0 => size.saturating_sub(1),
            1 => size + 3,
            _ => size,
        };
        let mut bytes = vec![0u8; n];
        let s = x::fmi3SerializeFMUState(c, h, bytes.as_mut_ptr(), n);
        if self.check(i, "fmi3SerializeFMUState", s) == OK {
            assert!(
                n >= size,
                "FINDING: fmi3SerializeFMUState OK into {n} < {size} bytes"
            );
            bytes.truncate(size);
            if self.blobs.len() < 8 {
                self.blobs.push(bytes);
            }
        }
    }

    pub(super) fn deserialize(&mut self, b: &mut Bytes, i: usize) {
        let mut bytes = match b.u8() % 8 {
            0 => {
                let n = b.below(64);
                b.take(n).to_vec()
            }
            _ if !self.blobs.is_empty() => self.blobs[b.below(self.blobs.len())].clone(),
            _ => Vec::new(),
        };
        if !bytes.is_empty() && b.u8() % 4 == 0 {
            let k = b.below(bytes.len());
            bytes[k] ^= 1 << b.below(8);
        }
        let mut h = if b.u8() % 4 == 0 {
            self.handle(b, i)
        } else {
            null_mut()
        };
        let before = h;
        let s = x::fmi3DeserializeFMUState(self.component(i), bytes.as_ptr(), bytes.len(), &mut h);
        if self.check(i, "fmi3DeserializeFMUState", s) == OK {
            assert!(
                !h.is_null(),
                "FINDING: fmi3DeserializeFMUState OK with a NULL state"
            );
            if let Some(slot) = self.slots[i].as_mut() {
                if before.is_null() || !slot.states.contains(&h) {
                    slot.states.push(h);
                }
            }
            let s = x::fmi3SetFMUState(self.component(i), h);
            self.check(i, "fmi3SetFMUState", s);
        }
    }
}
