#!/usr/bin/env bash
# Time the Newton-Euler dynamics against Pinocchio on the same model (scripts/bench_dynamics.py).
# Sets the project up first if needed; arguments go to the Python script.
#
# Usage: scripts/bench_dynamics.sh [--model default|seed|PATH] [--repeat N] [--min-time S]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
case "${1:-}" in -h|--help) awk 'NR > 1 && /^#/ {print; next} NR > 1 {exit}' "$0"; exit 0 ;; esac

ensure_setup
activate_env
cd "$ROOT"
exec python "$ROOT/scripts/bench_dynamics.py" "$@"
