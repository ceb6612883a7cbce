# Shared shell helpers for the scripts/ entry points. Source it; do not run it.
# Sets ROOT (checkout), VENV, WS; offers activate_env (venv + sourced workspace).
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${DAVINCI_VENV:-$ROOT/.venv}"
WS="$ROOT/ros_ws"

activate_env() {
  # shellcheck disable=SC1091
  source "$VENV/bin/activate"
  if [ ! -f "$WS/install/setup.bash" ]; then
    echo "error: workspace not built; run scripts/setup.sh" >&2
    return 1
  fi
  # colcon's setup files read unset variables
  set +u
  # shellcheck disable=SC1091
  source "$WS/install/setup.bash"
  set -u
  export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
  export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
  export PYTHONUNBUFFERED=1
}

ensure_setup() {
  "$ROOT/scripts/setup.sh" --quiet
}
