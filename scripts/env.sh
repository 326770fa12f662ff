#!/usr/bin/env bash
# Creates .venv with the pinned Python packages (idempotent); prints nothing when up to date.
# tests/requirements.txt names the top-level packages, tests/requirements.lock pins every package
# (scripts/lock.sh writes it). Also installs the Debian packages the tests need when missing.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
venv="$root/.venv"
stamp="$venv/.requirements"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
if ! cat "$root/tests/requirements.txt" "$root/tests/requirements.lock" | cmp -s - "$stamp"; then
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
    -r "$root/tests/requirements.txt" -c "$root/tests/requirements.lock"
  cat "$root/tests/requirements.txt" "$root/tests/requirements.lock" > "$stamp"
fi
# This checkout's Python on the venv's path, as an editable install does: the package flexarm
# (python/) and the study's and bench's modules (`import study.paper_study`, `bench.scipy_arm`).
site=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
printf '%s\n%s\n' "$root/python" "$root" > "$site/flexarm-checkout.pth"
# Debian packages (CI runs as root on a fresh machine): ecospy (tests/requirements.txt) loads
# libtbb12; the report test renders the pages in headless Chromium; OMSimulator's build needs
# libxerces-c3.2; PyFMI's Assimulo loads SUNDIALS, LAPACK and OpenBLAS.
missing=()
lib() { ldconfig -p | grep -q "$1" || missing+=("$2"); }
lib 'libtbb\.so\.12' libtbb12
command -v chromium >/dev/null || missing+=(chromium)
command -v chromedriver >/dev/null || missing+=(chromium-driver)
# OMSimulator's and PyFMI's builds (docs/engines.md): FLEXARM_ENGINES, by default shared/engines
# beside the repository's folder.
engines="${FLEXARM_ENGINES:-$root/../shared/engines}"
if [ -d "$engines/omsimulator" ]; then
  lib 'libxerces-c-3\.2\.so' libxerces-c3.2
fi
if [ -d "$engines/pyfmi" ]; then
  lib 'libsundials_cvodes\.so\.6' libsundials-cvodes6
  lib 'libsundials_idas\.so\.5' libsundials-idas5
  lib 'libsundials_kinsol\.so\.6' libsundials-kinsol6
  lib 'libgfortran\.so\.5' libgfortran5
  lib 'liblapack\.so\.3' liblapack3
  lib 'libopenblas\.so\.0' libopenblas0-pthread
fi
# The FMU checkers' fmusim (shared/checkers beside the repository's folder, as the tests look
# for it) loads SUNDIALS' CVode, libxml2 and minizip.
checkers="${FLEXARM_CHECKERS:-$root/../shared/checkers/bin}"
if [ -x "$checkers/fmusim" ]; then
  lib 'libsundials_cvode\.so\.6' libsundials-cvode6
  lib 'libxml2\.so\.2' libxml2
  lib 'libminizip\.so\.1' libminizip1
fi
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
  else
    echo "scripts/env.sh: missing Debian packages ${missing[*]}: install them with apt-get" >&2
  fi
fi
# PyFMI and Assimulo have no wheel in the registry for this Python: their wheels (CPython 3.11,
# built against numpy 2.4, docs/engines.md) go into .venv when the engines folder has them and
# .venv is CPython 3.11; --no-deps keeps the pinned numpy and scipy they run with.
wheels=$(ls "$engines"/pyfmi/wheels/*.whl 2>/dev/null || true)
if [ -n "$wheels" ]; then
  tag=$("$venv/bin/python" -c 'import sys; print("cp%d%d" % sys.version_info[:2])')
  want=$(for w in $wheels; do basename "$w"; done)
  if [ "$tag" != cp311 ]; then
    echo "scripts/env.sh: .venv is $tag, the PyFMI wheels are cp311: the PyFMI tests will skip" >&2
  elif [ "$want" != "$(cat "$venv/.pyfmi" 2>/dev/null)" ]; then
    # shellcheck disable=SC2086
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall $wheels
    echo "$want" > "$venv/.pyfmi"
  fi
fi
