#!/usr/bin/env bash
# The main job on the embedded default: sets up .venv if needed, then runs `embodied-pose demo`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/_setup.sh"
exec "$root/.venv/bin/embodied-pose" demo "$@"
