#!/usr/bin/env python3
"""Writes the hand-made seeds of fuzz/corpus/fmi3_calls/ (seed-*): typical and edge FMI 3.0 call
sequences in the byte encoding of the harness src/test_kit/fuzz/fmi3/ (op byte % OPS = 40, slot
byte, then the op's own bytes; variable index 2 is the first input of either FMU, the plant's
torque and the controller's theta_ref): Co-Simulation, Co-Simulation with event mode and Model
Exchange, both FMUs, n_modes from 1 to 8, the hard validity limit. The rest of the corpus is what
libFuzzer found, picked with select_corpus.py."""
import os

OUT = os.path.join(os.path.dirname(__file__), "..", "corpus", "fmi3_calls")
PLANT, CTRL = 0, 1
ME, CS, CS_EVENT, SE = 0, 3, 6, 7  # kind bytes: 0..=2 ME, 3..=5 CS, 6 CS with event mode, 7 SE


def inst(slot=0, model=PLANT, kind=CS, token=4, name=5, logging=0, logger=1, intermediate=1):
    b = bytes([0, slot, model, token, name, kind, logging, logger, intermediate])
    return b + (bytes([0]) if kind in (CS, CS_EVENT) else b"")


def initialize(slot=0, n_modes=None, set_value=False):
    config = bytes([0, 3, n_modes - 1, 2]) if n_modes else bytes([1])
    return bytes([9, slot]) + config + (bytes([0, 1, 0, 2, 4, 0]) if set_value else bytes([1]))


def step(slot=0, h=0):
    return bytes([19, slot, 0, 0, h, 1])


def get_float(slot=0, index=2):
    return bytes([13, slot, 1, 0, index, 4])


def set_float(slot=0, index=2, value=0):
    return bytes([15, slot, 1, 0, index, 4, value])


def me_step(slot=0, h=0):
    return bytes([29, slot, h, 1, 1])


def counts(slot=0):
    return bytes([31, slot])


def derivative(slot=0, adjoint=0, unknown=(0, 0), known=(4, 0)):
    return bytes([32, slot, 0, *unknown, 0, *known, adjoint, 4, 4, 1])


def dependencies(slot=0, index=0):
    return bytes([34, slot, 0, index, 4])


def get_state(slot=0):
    return bytes([35, slot, 1])


def serialize(slot=0):
    return bytes([37, slot, 0, 0, 2])


def deserialize(slot=0, flip=False):
    return bytes([38, slot, 1, 0]) + (bytes([0, 3, 5]) if flip else bytes([1])) + bytes([1])


def set_state(slot=0):
    return bytes([36, slot, 0, 0, 1])


def free_state(slot=0):
    return bytes([36, slot, 0, 0, 0])


def write(name, data):
    with open(os.path.join(OUT, "seed-" + name), "wb") as f:
        f.write(data)


def write_reproducer(name, data):
    with open(os.path.join(OUT, "repro-" + name), "wb") as f:
        f.write(data)


def main():
    os.makedirs(OUT, exist_ok=True)
    for model, name in ((PLANT, "plant"), (CTRL, "controller")):
        write(f"cs-{name}-run", inst(model=model) + initialize()
              + (set_float() + step() + get_float()) * 10)
        write(f"me-{name}-run", inst(model=model, kind=ME) + initialize()
              + (me_step() + get_float()) * 10 + counts() + derivative() + derivative(adjoint=1))
        write(f"cs-event-{name}-run", inst(model=model, kind=CS_EVENT) + initialize()
              + step() * 5 + bytes([22, 0, 21, 0, 1]) + step() * 5)
    for n in (1, 5, 8):
        write(f"n-modes-{n}", inst() + initialize(n_modes=n) + step() * 5 + counts()
              + get_float(index=3) + get_float(index=7))
        write(f"me-n-modes-{n}", inst(kind=ME) + initialize(n_modes=n) + me_step() * 3
              + counts() + derivative() + derivative(adjoint=1) + dependencies())
    # 1e6 N m (b.real's scaled choice: 1.0 x 10^6): the step from 1 ms breaks the hard limit
    # tip_deflection_limit and is refused (fmi3Discard, terminateSimulation, the FMU at tc).
    write("cs-hard-limit", inst() + initialize() + set_float(value=3) + bytes([26]) + step() * 3
          + get_float() + set_float() + step() * 2)
    write("me-hard-limit", inst(kind=ME) + initialize() + set_float(value=3) + bytes([26])
          + me_step() * 3 + get_float())
    write("state-roundtrip", inst() + initialize() + step() * 5 + get_state() + serialize()
          + step() * 5 + deserialize() + set_state() + free_state() + deserialize(flip=True))
    write("me-state-roundtrip", inst(kind=ME) + initialize() + me_step() * 3 + get_state()
          + serialize() + me_step() * 3 + deserialize() + set_state() + free_state())
    write("bad-instantiate",
          inst(token=0) + inst(slot=1, token=2) + inst(slot=2, name=0) + inst(name=1)
          + inst(name=2) + inst(kind=SE) + inst(intermediate=0) + inst(token=3))
    write("config-errors", inst() + bytes([4, 0, 0, 2]) + bytes([3, 0]) + bytes([4, 0, 0, 2])
          + bytes([4, 0, 1, 2]) + bytes([4, 0, 3, 7, 1]) + bytes([4, 0, 3, 1, 2]) + bytes([6, 0])
          + initialize() + bytes([3, 0]) + bytes([4, 0, 3, 2, 2]) + bytes([6, 0]))
    write("terminate-reset", inst() + initialize() + step() * 3 + bytes([10, 0, 11, 0])
          + initialize(n_modes=2) + step() * 3 + bytes([10, 0, 2, 0]))
    write("logging", inst(logging=1) + bytes([12, 0, 2, 1, 3, 1, 1, 1, 1, 1]) + initialize()
          + step() + bytes([12, 0, 0, 1, 0]) + bytes([23, 0, 24, 0, 25, 0, 0]))
    write("other-types", inst() + initialize()
          + b"".join(bytes([18, 0, 1, 0, 5, 4, k]) for k in range(10))
          + b"".join(bytes([17, 0, 1, 0, 5, 4, k, 1]) for k in range(4)) + bytes([39, 0]))
    # fmi3GetOutputDerivatives with no value reference and nValues = 1 must be fmi3Error (nValues
    # is the values the references hold), not fmi3OK with the value unwritten.
    write_reproducer("output-derivatives-n-values", inst() + initialize() + bytes([21, 0, 0, 0, 1]))
    # The same for a type no variable has: fmi3GetString with no reference and nValues = 1 was
    # fmi3OK with the string pointer unwritten.
    write_reproducer("untyped-n-values", inst() + bytes([18, 0, 0, 1, 6]))
    write("me-nan-states", inst(kind=ME) + initialize()
          + bytes([26, 0, 4] + [4, 4] * 6) + bytes([27, 0, 0, 4, 1]) + bytes([27, 0, 1, 4, 1])
          + bytes([27, 0, 2, 4, 1]) + bytes([27, 0, 3, 4, 1]) + bytes([26, 0, 1] + [0] * 7))


if __name__ == "__main__":
    main()
