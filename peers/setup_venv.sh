#!/usr/bin/env bash
# Installs the pinned Python peers into peers/.venv (only needed to regenerate
# fixtures or run the benchmarks; the test suite itself needs no Python).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
if [ ! -x "$here/.venv/bin/python" ]; then
  python3 -m venv "$here/.venv"
fi
"$here/.venv/bin/pip" install --quiet --disable-pip-version-check -r "$here/requirements.txt"
echo "peers venv ready: $here/.venv/bin/python"
