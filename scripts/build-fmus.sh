#!/usr/bin/env bash
# Builds the cdylib in release mode and packages fmus/FlexibleArm.fmu and fmus/ArmController.fmu.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --quiet --release --bin package -- fmus
