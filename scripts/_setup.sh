#!/usr/bin/env bash
# Creates .venv in the repository root (once) and installs the package with its test tools, the video extra, the
# scale extra (Ray: the tests start a local Ray head on loopback) and the train extra (PyTorch CPU, the trainers).
# Re-running is cheap: the install is skipped while pyproject.toml is unchanged.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
PYTHON="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
stamp=".venv/.embodied-pose-installed"
want="$(sha256sum pyproject.toml | cut -d' ' -f1)"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  .venv/bin/python -m pip install --quiet --upgrade pip
  .venv/bin/python -m pip install --quiet -e ".[dev,video,scale,train]"
  echo "$want" > "$stamp"
fi
