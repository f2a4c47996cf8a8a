#!/usr/bin/env bash
# Creates .venv in the repository root (once) and installs the package with its test tools, the video extra, the
# scale extra (Ray: the tests start a local Ray head on loopback) and the train extra (PyTorch CPU, the trainers).
# With npm on the machine it also installs web/'s packages (the glTF validator the export tests run).
# Re-running is cheap: each install is skipped while its manifest is unchanged.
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
if command -v npm > /dev/null; then
  web_stamp="web/node_modules/.embodied-pose-installed"
  web_want="$(sha256sum web/package-lock.json | cut -d' ' -f1)"
  if [ ! -f "$web_stamp" ] || [ "$(cat "$web_stamp")" != "$web_want" ]; then
    (cd web && npm ci --silent --no-audit --no-fund)
    echo "$web_want" > "$web_stamp"
  fi
else
  echo "note: npm not found; the tests that run the Khronos glTF validator will be skipped" >&2
fi
