#!/usr/bin/env bash
# Writes tests/requirements.lock: every package tests/requirements.txt pulls in, pinned, as
# resolved in a fresh venv. scripts/env.sh installs requirements.txt under these constraints, so
# a package added to requirements.txt installs before the lock knows it; run this to pin it too.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
venv=$(mktemp -d)
trap 'rm -rf "$venv"' EXIT
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$root/tests/requirements.txt"
{
  echo "# The whole Python dependency set, pinned: written by scripts/lock.sh from tests/requirements.txt"
  echo "# ($("$venv/bin/python" -c 'import platform; print("CPython", platform.python_version(), platform.machine())')). Do not edit by hand."
  "$venv/bin/python" -m pip freeze --all --disable-pip-version-check | grep -v '^pip==' | LC_ALL=C sort -f
} > "$root/tests/requirements.lock"
echo "wrote tests/requirements.lock ($(grep -vc '^#' "$root/tests/requirements.lock") packages)"
