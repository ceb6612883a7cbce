#!/usr/bin/env bash
# Benchmark the lockstep graph (steps/s, real-time factor) against the rclpy transport.
# Usage: scripts/bench_graph.sh [--steps N] [--rounds N]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
case "${1:-}" in -h|--help) awk 'NR > 1 && /^#/ {print; next} NR > 1 {exit}' "$0"; exit 0 ;; esac
ensure_setup
activate_env
exec python "$ROOT/scripts/bench_graph.py" "$@"
