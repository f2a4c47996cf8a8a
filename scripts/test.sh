#!/usr/bin/env bash
# The test command: sets up .venv if needed, then lints and runs the whole test suite.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/_setup.sh"
cd "$root"
.venv/bin/python -m ruff check embodied_pose tests bench
.venv/bin/python -m pytest "$@"
