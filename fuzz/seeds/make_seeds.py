#!/usr/bin/env python3
"""Writes the hand-made seeds of fuzz/corpus/fmi2_calls/ (seed-*): typical and edge call
sequences in the byte encoding of src/test_kit/fuzz/fmi2/ (op byte % OPS = 50, slot byte, then
the op's own bytes), Co-Simulation (fmuType byte 5) and Model Exchange (fmuType byte 10). The
rest of the corpus is what libFuzzer found, picked with select_corpus.py."""
import os, struct

OUT = os.path.join(os.path.dirname(__file__), "..", "corpus", "fmi2_calls")
PLANT, CTRL = 0, 1
CS_TYPE, ME_TYPE = 5, 10  # fmuType bytes: 3..=9 -> fmi2CoSimulation, 10..=15 -> fmi2ModelExchange
PLANT_NX = 6

def inst(slot=0, model=PLANT, name=5, ftype=5, res=2, cb=5, log=1, vis=0):
    return bytes([0, slot, model, name, ftype, res, cb, log, vis])

def setup(slot=0, start=0, tol=0, tol_def=1, stop_def=0, stop=1):
    return bytes([3, slot, 1, start, tol_def, tol, stop_def, stop])

def init(slot=0):
    return bytes([4, slot, 5, slot])

def master_step(slot=0, var=1, value=0, h=0, read=2):
    # op 31: set_real(n=1, declared variable #var, value kind), do_step(tc = time, h kind),
    # get_real(n=1, declared variable #read)
    return bytes([31, slot, 1, 0, var, value, 0, h, 0, 1, 0, read])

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

# --- Model Exchange -------------------------------------------------------------------------

def me_inst(slot=0, model=PLANT):
    return inst(slot=slot, model=model, ftype=ME_TYPE)

def exit_init(slot=0):
    return bytes([5, slot])

def new_discrete_states(slot=0):
    return bytes([33, slot, 1])

def enter_event_mode(slot=0):
    return bytes([32, slot])

def enter_ct_mode(slot=0):
    return bytes([34, slot])

def me_init(slot=0, me=True):
    # op 48: SetupExperiment(start 0, tolerance defined), Enter/ExitInitializationMode, and for
    # ME fmi2NewDiscreteStates + fmi2EnterContinuousTimeMode
    return bytes([48, slot, 0, 1, 1]) + (bytes([1]) if me else b"")

def get_real_one(index=2):
    # vrs: n = 1, a declared variable by index (2 = theta / the controller's 3rd variable)
    return bytes([1, 0, index])

def me_step(slot=0, h=0, index=2):
    # op 43: GetDerivatives, GetContinuousStates, SetTime(t + h), SetContinuousStates(x + h dx),
    # CompletedIntegratorStep(noSetPrior 1, no NULL), GetReal
    return bytes([43, slot, h, 1, 1]) + get_real_one(index)

def set_time(slot=0, kind=0):
    return bytes([36, slot, kind])

def completed(slot=0):
    return bytes([35, slot, 1, 1])

def set_states(slot=0, nx=PLANT_NX, length=0, value=(0,)):
    # op 37: length kind (0 = the model's), nx reals (each the bytes `value`; 0 = the nominal,
    # (4, 4) = NaN, (7, 8 bytes) = those bits), NULL byte
    return bytes([37, slot, length] + list(value) * nx + ([1] if nx else []))

def set_real_one(slot=0, index=1, value=(0,)):
    # op 11: n = 1, declared variable #index (0-based; 1 = the plant's torque), the value's bytes
    return bytes([11, slot, 1, 0, index, *value])

def get_vector(op, slot=0, length=0, nonempty=True):
    return bytes([op, slot, length] + ([1] if nonempty else []))

GET_STATES, GET_NOMINALS, GET_DERIVATIVES, GET_INDICATORS = 39, 40, 41, 42

def event_iteration(slot=0):
    return bytes([46, slot, 1, 1])

def dd_all(slot=0, knowns_n=7):
    # op 27: unknowns = derivatives + outputs, knowns = states + inputs, seeds 1.0, no NULL
    return bytes([27, slot, 7, 7] + [0, 0] * knowns_n + [1])

def dd_inputs(slot=0, inputs_n=1):
    # op 27: unknowns = derivatives + outputs, knowns = the inputs (what CS allows), seeds 1.0
    return bytes([27, slot, 7, 6] + [0, 0] * inputs_n + [1])

def dd_one(slot=0, unknown=(2, 0), known=(0, 0), seed=(0, 0)):
    # one unknown (kind 2 = a derivative, 6 = an output), one known (0 = a state, 4 = an input)
    return bytes([27, slot, 1, *unknown, 1, *known, *seed, 1])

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
write("unsupported", inst() + setup() + init() + bytes([28, 0, 1, 0, 1, 0, 28, 0, 1, 0, 1, 1, 28, 0, 1, 0, 1, 2])
      + bytes([29, 0, 3, 1, 1, 29, 0, 1, 1, 3, 29, 0, 0, 0, 0, 0, 0, 1, 0]))
write("reset-terminate", inst() + setup() + init() + steps + bytes([25, 0, 24, 0]) + setup() + init() + steps)
write("parameters", inst() + bytes([11, 0, 5, 0, 13, 2, 0, 14, 3, 0, 15, 7, 0, 16, 0]) + setup() + init() + steps)
write("stale-handle", inst() + setup() + init() + get_state() + free_state() + bytes([18, 0, 5, 0]) + bytes([19, 0, 1, 5, 0]))

# Model Exchange sequences.
me_steps = b"".join(me_step() for _ in range(6))
write("me-plant-run", me_inst() + set_real_one(index=21, value=(2, 200)) + me_init() + set_real_one()
      + me_steps + set_real_one(value=(6, 0, 0x90)) + me_steps)
write("me-plant-single-calls", me_inst() + setup() + init() + new_discrete_states() + enter_ct_mode()
      + get_vector(GET_STATES) + get_vector(GET_DERIVATIVES) + get_vector(GET_NOMINALS)
      + get_vector(GET_INDICATORS, nonempty=False) + set_time() + set_states() + completed()
      + event_iteration() + me_step() + bytes([25, 0]))
write("me-controller-run", me_inst(model=CTRL) + me_init() + b"".join(me_step(index=4) for _ in range(4))
      + get_vector(GET_STATES, nonempty=False) + get_vector(GET_DERIVATIVES, nonempty=False))
write("me-directional-derivatives", me_inst() + me_init() + me_step() + dd_all() + dd_one()
      + dd_one(unknown=(6, 0), known=(4, 0)) + dd_one(unknown=(2, 3), known=(0, 5), seed=(7, 7, 0, 0, 0, 0, 0, 0, 0xf0, 0x7f))
      + me_step() + dd_all())
write("cs-directional-derivatives", me_inst(slot=1, model=CTRL) + inst() + setup() + init() + master_step()
      + dd_one(unknown=(6, 8), known=(4, 0)) + dd_one(unknown=(6, 0), known=(4, 0)) + master_step() + dd_one()
      + me_init(slot=1) + dd_inputs(slot=1, inputs_n=9) + me_step(slot=1, index=4)
      + inst(slot=2, model=CTRL) + me_init(slot=2, me=False) + dd_inputs(slot=2, inputs_n=9))
write("me-nx-mismatch", me_inst() + me_init() + get_vector(GET_STATES, length=12)
      + me_inst(slot=1) + me_init(slot=1) + get_vector(GET_DERIVATIVES, slot=1, length=13)
      + me_inst(slot=2) + me_init(slot=2) + bytes([37, 2, 15, 7] + [0] * 7 + [1]))
write("me-nan-states", me_inst() + me_init() + set_states(value=(4, 4)) + me_step()
      + set_states(value=(7, 0, 0, 0, 0, 0, 0, 0xf0, 0x7f)) + me_step()
      + set_states(value=(7, 0, 0, 0, 0, 0, 0, 0xe0, 0x7f)) + me_step() + set_time(kind=11) + set_time(kind=10) + me_step())
write("me-on-cs-and-cs-on-me", inst() + setup() + init() + me_step() + inst(slot=1, ftype=ME_TYPE) + me_init(slot=1)
      + master_step(slot=1) + bytes([29, 1, 1, 1, 1]))
write("me-state-roundtrip", me_inst() + me_init() + me_steps + get_state() + serialize() + deserialize()
      + set_state() + me_step() + free_state())
write("me-deserialize-cs-state", inst() + setup() + init() + master_step() + get_state() + serialize()
      + me_inst(slot=1) + me_init(slot=1) + deserialize(slot=1) + bytes([18, 1, 0, 0]) + me_step(slot=1))
write("me-reset-terminate", me_inst() + me_init() + me_steps + bytes([25, 0]) + get_vector(GET_STATES)
      + bytes([24, 0]) + me_init() + me_steps)
write("me-event-mode", me_inst() + me_init() + me_step() + enter_event_mode() + set_real_one()
      + get_vector(GET_DERIVATIVES) + dd_all() + new_discrete_states() + enter_ct_mode() + me_step())

# Reproducers (src/test_kit/fuzz/fmi2/mod.rs, MASK_KNOWN_FINDINGS): Model Exchange results that overflow must not be fmi2OK.
HUGE = (7, 0, 0, 0, 0, 0, 0, 0xe0, 0x7f)  # 8.99e307
MAX = (7, 7, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xef, 0x7f)  # a seed of 1.8e308

def write_reproducer(name, data):
    with open(os.path.join(OUT, "repro-" + name), "wb") as f:
        f.write(data)

# x = 8.99e307 accepted; d der(theta_dot) / d theta_dot with seed 0 overflows to NaN
write_reproducer("me-huge-states-dd-nan", me_inst() + me_init() + set_states(value=HUGE)
              + dd_one(unknown=(2, 3), known=(0, 3), seed=(0, 3)))
# fmi2GetDerivatives says fmi2Discard there, and fmi2GetReal(energy) overflows to NaN
write_reproducer("me-huge-states-getreal-nan", me_inst() + me_init() + set_states(value=HUGE)
              + get_vector(GET_DERIVATIVES) + bytes([9, 0, 1, 0, 11]))
# d der(delta_dot[1]) / d delta[1] with seed 1.8e308 at the start state overflows to -inf
write_reproducer("dd-seed-overflow", me_inst() + me_init() + dd_one(unknown=(2, 4), known=(0, 1), seed=MAX))
print("wrote", len(os.listdir(OUT)), "files to", OUT)
