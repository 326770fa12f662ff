//! FMU states: get, set, free, serialize and deserialize, with live, freed and foreign handles and
//! fuzzed bytes.

use super::*;

impl World {
    /// A state handle: mostly a live one of this instance, sometimes stale, foreign or NULL.
    pub(super) fn handle(&self, b: &mut Bytes, i: usize) -> *mut c_void {
        let own = self.slots[i].as_ref().map_or(&[][..], |s| &s.states[..]);
        match b.u8() % 8 {
            0..=4 if !own.is_empty() => own[b.below(own.len())],
            5 if !self.stale.is_empty() => self.stale[b.below(self.stale.len())],
            6 => {
                let foreign: Vec<_> = self
                    .slots
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| *k != i)
                    .filter_map(|(_, s)| s.as_ref())
                    .flat_map(|s| s.states.iter().copied())
                    .collect();
                if foreign.is_empty() {
                    null_mut()
                } else {
                    foreign[b.below(foreign.len())]
                }
            }
            _ => null_mut(),
        }
    }

    pub(super) fn remember(&mut self, i: usize, h: *mut c_void) {
        if h.is_null() {
            return;
        }
        if let Some(slot) = self.slots[i].as_mut() {
            if !slot.states.contains(&h) {
                slot.states.push(h);
            }
        }
        self.stale.retain(|&x| x != h);
    }

    pub(super) fn get_state(&mut self, b: &mut Bytes, i: usize) {
        let c = self.component(i);
        if b.u8() % 16 == 0 {
            let s = fmi2GetFMUstate(c, null_mut());
            self.check(i, "fmi2GetFMUstate(NULL)", s);
            return;
        }
        // A NULL slot makes a new state; a non-NULL one is overwritten (2.1.8).
        let mut h = if b.u8() % 4 == 0 {
            self.handle(b, i)
        } else {
            null_mut()
        };
        let before = h;
        let s = fmi2GetFMUstate(c, &mut h);
        self.check(i, "fmi2GetFMUstate", s);
        if s == OK {
            assert!(!h.is_null(), "fmi2GetFMUstate returned OK and a NULL state");
            if !before.is_null() {
                assert_eq!(h, before, "fmi2GetFMUstate moved an existing state");
            }
            self.remember(i, h);
        }
    }

    pub(super) fn set_state(&mut self, b: &mut Bytes, i: usize) {
        let h = self.handle(b, i);
        let s = fmi2SetFMUstate(self.component(i), h);
        self.check(i, "fmi2SetFMUstate", s);
    }

    pub(super) fn free_state(&mut self, b: &mut Bytes, i: usize) {
        let c = self.component(i);
        if b.u8() % 16 == 0 {
            let s = fmi2FreeFMUstate(c, null_mut());
            self.check(i, "fmi2FreeFMUstate(NULL)", s);
            return;
        }
        let mut h = self.handle(b, i);
        let before = h;
        let s = fmi2FreeFMUstate(c, &mut h);
        self.check(i, "fmi2FreeFMUstate", s);
        if s == OK && !before.is_null() {
            assert!(
                h.is_null(),
                "fmi2FreeFMUstate returned OK but did not clear the handle"
            );
            if let Some(slot) = self.slots[i].as_mut() {
                slot.states.retain(|&x| x != before);
            }
            self.stale.push(before);
        }
    }

    pub(super) fn serialize(&mut self, b: &mut Bytes, i: usize) {
        let c = self.component(i);
        let h = self.handle(b, i);
        let mut size = usize::MAX;
        let s = if b.u8() % 16 == 0 {
            fmi2SerializedFMUstateSize(c, h, null_mut())
        } else {
            fmi2SerializedFMUstateSize(c, h, &mut size)
        };
        self.check(i, "fmi2SerializedFMUstateSize", s);
        let (buf_len, pass_null) = if s == OK {
            assert!(
                size > 0 && size < 1 << 20,
                "fmi2SerializedFMUstateSize = {size}"
            );
            match b.u8() % 8 {
                0 => (size - 1, false),
                1 => (0, true),
                2 => (size + 17, false),
                _ => (size, false),
            }
        } else {
            (b.below(200), false)
        };
        let mut buf = vec![0xa5u8; buf_len];
        let p = if pass_null {
            null_mut()
        } else {
            buf.as_mut_ptr() as *mut c_char
        };
        let s2 = fmi2SerializeFMUstate(c, h, p, buf_len);
        self.check(i, "fmi2SerializeFMUstate", s2);
        if s2 == OK && s == OK {
            assert!(
                buf_len >= size,
                "fmi2SerializeFMUstate accepted a short buffer"
            );
            buf.truncate(size);
            if self.blobs.len() < 8 {
                self.blobs.push(buf);
            } else {
                let k = b.below(8);
                self.blobs[k] = buf;
            }
        }
    }

    pub(super) fn deserialize(&mut self, b: &mut Bytes, i: usize) {
        let c = self.component(i);
        let (mut bytes, pristine) = if self.blobs.is_empty() || b.u8() % 8 == 0 {
            let n = b.below(256);
            (b.take(n).to_vec(), false)
        } else {
            (self.blobs[b.below(self.blobs.len())].clone(), true)
        };
        let mut mutated = false;
        let mutations = b.u8() % 4;
        for _ in 0..mutations {
            if bytes.is_empty() {
                break;
            }
            mutated = true;
            match b.u8() % 6 {
                0 => {
                    let k = b.u16() as usize % bytes.len();
                    bytes[k] ^= 1 << (b.u8() % 8);
                }
                1 => {
                    let k = b.u16() as usize % bytes.len();
                    bytes[k] = b.u8();
                }
                2 => {
                    let k = b.u16() as usize % (bytes.len() + 1);
                    bytes.truncate(k);
                }
                3 => {
                    let extra = b.below(16);
                    let tail = b.take(extra).to_vec();
                    bytes.extend_from_slice(&tail);
                }
                4 => {
                    // Overwrite 8 bytes with a chosen f64 (reaches the model's own checks).
                    let k = b.u16() as usize % bytes.len();
                    let v = b.real(1.0).to_le_bytes();
                    for (j, x) in v.iter().enumerate() {
                        if let Some(slot) = bytes.get_mut(k + j) {
                            *slot = *x;
                        }
                    }
                }
                _ => {
                    // Overwrite a byte and recompute the checksum, so that corrupt contents
                    // get past the checksum to the parser and the plausibility checks.
                    if bytes.len() > 8 {
                        let body = bytes.len() - 8;
                        let k = b.u16() as usize % body;
                        bytes[k] = b.u8();
                        let sum = crate::byte_codec::checksum(&bytes[..body]);
                        bytes[body..].copy_from_slice(&sum.to_le_bytes());
                    }
                }
            }
        }
        let mut h = if b.u8() % 4 == 0 {
            self.handle(b, i)
        } else {
            null_mut()
        };
        let s = if b.u8() % 32 == 0 {
            fmi2DeSerializeFMUstate(c, bytes.as_ptr() as *const c_char, bytes.len(), null_mut())
        } else if bytes.is_empty() && b.bool() {
            fmi2DeSerializeFMUstate(c, null(), 0, &mut h)
        } else {
            fmi2DeSerializeFMUstate(c, bytes.as_ptr() as *const c_char, bytes.len(), &mut h)
        };
        self.check(i, "fmi2DeSerializeFMUstate", s);
        if s == OK {
            self.remember(i, h);
        }
        let _ = (pristine, mutated);
    }
}
