#!/usr/bin/env python3
"""Writes the hand-made seeds of fuzz/corpus/fmi2_calls/ (seed-*): typical and edge call
sequences in the byte encoding of fuzz_targets/harness.rs (op byte % 32, slot byte, then the
op's own bytes). The rest of the corpus is what libFuzzer found, minimised with -merge=1."""
import os, struct

OUT = os.path.join(os.path.dirname(__file__), "..", "corpus", "fmi2_calls")
PLANT, CTRL = 0, 1

def inst(slot=0, model=PLANT, name=5, ftype=5, res=2, cb=5, log=1, vis=0):
    return bytes([0, slot, model, name, ftype, res, cb, log, vis])

def setup(slot=0, start=0, tol=0, tol_def=1, stop_def=0, stop=1):
    return bytes([3, slot, 1, start, tol_def, tol, stop_def, stop])

def init(slot=0):
    return bytes([4, slot, 5, slot])

def master_step(slot=0, var=1, value=0, h=0):
    # op 31: set_real(n=1, declared vr #var, value kind), do_step(tc=time, h kind), get all
    return bytes([31, slot, 1, 0, var, value, 0, h, 0, 7, 1])

def get_state(slot=0):
    return bytes([16, slot, 1, 1])

def serialize(slot=0, size_kind=3):
    return bytes([20, slot, 0, 0, 1, size_kind])

def deserialize(slot=0, mutations=b""):
    n = len(mutations) and mutations[0]
    return bytes([22, slot, 1, 0]) + (mutations or b"\x00") + bytes([1, 1])

def set_state(slot=0):
    return bytes([18, slot, 0, 0])

def free_state(slot=0):
    return bytes([19, slot, 1, 0, 0])

def write(name, data):
    with open(os.path.join(OUT, "seed-" + name), "wb") as f:
        f.write(data)

os.makedirs(OUT, exist_ok=True)
steps = b"".join(master_step(h=0) for _ in range(5))
write("plant-run", inst() + setup() + init() + steps)
write("controller-run", inst(model=CTRL) + setup() + init() + b"".join(master_step(var=4) for _ in range(5)))
write("plant-state-roundtrip", inst() + setup() + init() + steps + get_state() + serialize()
      + deserialize() + set_state() + master_step() + free_state() + bytes([2, 0]))
write("controller-state-roundtrip", inst(model=CTRL) + setup() + init() + master_step(var=1)
      + get_state() + serialize() + deserialize() + set_state() + free_state())
write("deserialize-bitflip", inst() + setup() + init() + get_state() + serialize()
      + deserialize(mutations=bytes([1, 0, 9, 0, 3])))
write("deserialize-truncate", inst() + setup() + init() + get_state() + serialize()
      + deserialize(mutations=bytes([1, 2, 40, 0])))
write("deserialize-resummed", inst() + setup() + init() + get_state() + serialize()
      + deserialize(mutations=bytes([1, 5, 60, 0, 0xff])))
write("foreign-state", inst() + inst(slot=1, model=CTRL) + setup() + init() + get_state()
      + serialize() + deserialize(slot=1) + bytes([18, 1, 6, 0]))
write("stop-time", inst() + setup(stop_def=1, stop=2) + init() + b"".join(master_step(h=8) for _ in range(8)))
write("nan-input", inst() + setup() + init() + master_step(value=4) + bytes([11, 0, 1, 0, 1, 4, 4]))
write("big-step", inst() + setup() + init() + bytes([6, 0, 0, 13, 2, 0]))
write("bad-guid", inst(model=12) + inst(model=15) + inst(name=0) + inst(name=1) + inst(ftype=0) + inst(cb=0) + inst(cb=1))
write("logging", inst() + bytes([26, 0, 0, 3, 0, 0, 0, 1, 0, 2, 5, 1]) + bytes([26, 0, 0, 0, 0, 1]))
write("unsupported", inst() + setup() + init() + bytes([27, 0, 1, 0, 1, 0, 28, 0, 1, 0, 1, 3])
      + bytes([29, 0, 3, 1, 1, 29, 0, 1, 1, 3, 29, 0, 0, 0, 0, 0, 0, 1, 0]))
write("reset-terminate", inst() + setup() + init() + steps + bytes([25, 0, 24, 0]) + setup() + init() + steps)
write("parameters", inst() + bytes([11, 0, 5, 0, 13, 2, 0, 14, 3, 0, 15, 7, 0, 16, 0]) + setup() + init() + steps)
write("stale-handle", inst() + setup() + init() + get_state() + free_state() + bytes([18, 0, 5, 0]) + bytes([19, 0, 1, 5, 0]))
print("wrote", len(os.listdir(OUT)), "files to", OUT)
