#!/usr/bin/env bash
# Creates .venv with the pinned Python packages (idempotent); prints nothing when up to date.
# tests/requirements.txt names the top-level packages, tests/requirements.lock pins every package
# (scripts/lock.sh writes it). Also installs Debian's chromium and chromium-driver when missing
# (the report test renders the pages in headless Chromium).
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
if ! command -v chromium >/dev/null || ! command -v chromedriver >/dev/null; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null
  else
    echo "scripts/env.sh: chromium and chromedriver are missing; install them (Debian: apt-get install chromium chromium-driver)" >&2
  fi
fi
