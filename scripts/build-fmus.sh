#!/usr/bin/env bash
# Builds the cdylib in release mode and packages fmus/FlexibleArm.fmu and fmus/ArmController.fmu
# (FMI 2.0), fmus/fmi3/FlexibleArm.fmu and fmus/fmi3/ArmController.fmu (FMI 3.0), and the FMI 2.0
# N-mode variants fmus/FlexibleArm_<N>modes.fmu and fmus/ArmController_<N>modes.fmu (N = 1, 3 to
# 8; the same binary, so each costs only its zip) that the Python tests run.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --quiet --release --bin package -- fmus
for n in 1 3 4 5 6 7 8; do
  cargo run --quiet --release --bin package -- fmus --modes "$n" >/dev/null
done
