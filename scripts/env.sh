#!/usr/bin/env bash
# Creates .venv with the pinned Python packages (idempotent); prints nothing when up to date.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
venv="$root/.venv"
stamp="$venv/.requirements"
# ecospy (tests/requirements.txt) loads Debian's libtbb12: install it where it is missing
# (CI runs as root on a fresh machine).
if ! ldconfig -p | grep 'libtbb\.so\.12' >/dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libtbb12 >/dev/null
fi
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
if ! cmp -s "$root/tests/requirements.txt" "$stamp"; then
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$root/tests/requirements.txt"
  cp "$root/tests/requirements.txt" "$stamp"
fi
