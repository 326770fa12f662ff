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
# Debian packages (CI runs as root on a fresh machine): ecospy (tests/requirements.txt) loads
# libtbb12; the report test renders the pages in headless Chromium.
missing=()
ldconfig -p | grep 'libtbb\.so\.12' >/dev/null || missing+=(libtbb12)
command -v chromium >/dev/null || missing+=(chromium)
command -v chromedriver >/dev/null || missing+=(chromium-driver)
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
  else
    echo "scripts/env.sh: missing Debian packages ${missing[*]}: install them with apt-get" >&2
  fi
fi
