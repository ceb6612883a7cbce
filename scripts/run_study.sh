#!/usr/bin/env bash
# Reproduce the seed's study through the ROS graph: PD unit steps (§3.1), computed-torque
# regulation with mismatch and noise (§4.1), the suture at t_f = 5, 10, 15 s with PD and
# computed torque, both time laws, both presets (§5.1). Records every run, analyses the
# bags and writes OUT/report.md. A failed run is reported; the study goes on.
#
# Usage: scripts/run_study.sh [--out DIR] [--groups main,pd_step,ct_regulation,suture] [--tf 5,10,15]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
out="$ROOT/runs/study_$(date +%Y%m%d-%H%M%S)"
args=()
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) awk 'NR > 1 && /^#/ {print; next} NR > 1 {exit}' "$0"; exit 0 ;;
    --out) out="$2"; shift 2 ;;
    *) args+=("$1"); shift ;;
  esac
done
ensure_setup
activate_env
export DAVINCI_ROOT="$ROOT"
exec python -m davinci_experiments.study --out "$out" "${args[@]}"
