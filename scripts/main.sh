#!/usr/bin/env bash
# The main job: set up if needed, run the default suture with PD and with computed torque
# through the ROS graph, record both, analyse the bags and write the comparison report.
#
# Usage: scripts/main.sh [--out DIR]     (default runs/main_<time>)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
out="$ROOT/runs/main_$(date +%Y%m%d-%H%M%S)"
case "${1:-}" in
  -h|--help) awk 'NR > 1 && /^#/ {print; next} NR > 1 {exit}' "$0"; exit 0 ;;
  --out) out="$2" ;;
esac
"$ROOT/scripts/setup.sh"
activate_env
export DAVINCI_ROOT="$ROOT"
python -m davinci_experiments.study --groups main --out "$out"
echo "main: report written to $out/report.md (figures in $out/analysis/main/)"
