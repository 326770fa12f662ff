//! The fuzz harnesses over the exported C functions, one per standard, each split by group of
//! calls: `fmi2` (the libFuzzer target fmi2_calls) and `fmi3` (fmi3_calls). The targets of
//! `fuzz/fuzz_targets/` and the stable replay test `tests/fuzz_replay.rs` call the same `run`;
//! `bytes` decodes an input for both.
//!
//! The harnesses go through the safe wrappers of the kit only: they are not a C boundary.
#![deny(unsafe_code)]

pub mod bytes;
pub mod fmi2;
pub mod fmi3;

use bytes::Bytes;
use libc::{c_int, c_void};

/// A standard's FreeFMUState (fmi2FreeFMUstate, fmi3FreeFMUState): instance, state handle.
type FreeState = fn(*mut c_void, *mut *mut c_void) -> c_int;

/// A harness's world: its instances, and the operations and checks of its standard.
trait Harness {
    /// The standard's FreeFMUState and its name.
    const FREE_STATE: (FreeState, &'static str);
    /// One operation, decoded from `b`.
    fn one(&mut self, b: &mut Bytes);
    /// The checks after each operation.
    fn after_op(&mut self);
    /// Each live instance with its live FMU states.
    fn live(&mut self) -> impl Iterator<Item = (*mut c_void, &mut Vec<*mut c_void>)>;
}

/// One input through a harness, the same in both: at most `max_ops` operations, then the
/// end. An instance that holds an odd number of FMU states frees each through FreeFMUState,
/// which may answer anything but Fatal; the others are left to FreeInstance, called for each
/// live instance as the world is dropped.
fn run_input<H: Harness>(mut w: H, data: &[u8], max_ops: usize) {
    let mut b = Bytes::new(data);
    let mut ops = 0;
    while !b.done() && ops < max_ops {
        w.one(&mut b);
        ops += 1;
    }
    let (free, what) = H::FREE_STATE;
    for (c, states) in w.live() {
        if states.len() % 2 == 1 {
            for mut h in std::mem::take(states) {
                let s = free(c, &mut h);
                assert!((0..=3).contains(&s), "{what} at the end returned {s}");
            }
        }
    }
    w.after_op();
}
