#!/usr/bin/env bash
# Start one node of the graph alone, for users composing their own graph.
#
# Usage: scripts/run_node.sh NODE [--ros-args ...]
#   NODE: plant_node | pd_controller_node | computed_torque_node | trajectory_node | recorder_node
# Without --params-file the node's installed config/*.yaml is used. Uses the caller's
# ROS_DOMAIN_ID (default 0) and localhost-only discovery unless ROS_AUTOMATIC_DISCOVERY_RANGE
# is set. Example:
#   ROS_DOMAIN_ID=7 scripts/run_node.sh plant_node --ros-args -p duration_s:=2.0 -r __ns:=/psm1
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
node="${1:-}"
case "$node" in
  -h|--help|"") awk 'NR > 1 && /^#/ {print; next} NR > 1 {exit}' "$0"; [ -n "$node" ]; exit $? ;;
  plant_node) pkg=davinci_dynamics; cfg=plant.yaml ;;
  pd_controller_node) pkg=davinci_control; cfg=pd_controller.yaml ;;
  computed_torque_node) pkg=davinci_control; cfg=computed_torque.yaml ;;
  trajectory_node) pkg=davinci_trajectory; cfg=trajectory.yaml ;;
  recorder_node) pkg=davinci_experiments; cfg=recorder.yaml ;;
  *) echo "run_node: unknown node '$node' (see --help)" >&2; exit 2 ;;
esac
shift
ensure_setup
activate_env
exe="$WS/install/$pkg/lib/$pkg/$node"
defaults="$WS/install/$pkg/share/$pkg/config/$cfg"
extra=()
if [[ " $* " != *" --params-file "* ]] && [ -f "$defaults" ]; then
  if [[ " $* " == *" --ros-args "* ]]; then extra=(); set -- "$@" --params-file "$defaults"
  else extra=(--ros-args --params-file "$defaults"); fi
fi
exec "$exe" "$@" "${extra[@]}"
