#!/usr/bin/env bash
# Set up the project on this machine: a virtual environment with the pinned
# dependencies (requirements.txt) and a colcon build of ros_ws/.
# Idempotent: a second run with nothing changed only compares two hashes.
#
# Usage: scripts/setup.sh [--quiet] [--force]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"

quiet=0; force=0
for arg in "$@"; do
  case "$arg" in
    --quiet) quiet=1 ;;
    --force) force=1 ;;
    -h|--help) awk 'NR > 1 && /^#/ {print; next} NR > 1 {exit}' "$0"; exit 0 ;;
    *) echo "setup.sh: unknown argument '$arg'" >&2; exit 2 ;;
  esac
done
say() { [ "$quiet" = 1 ] || echo "setup: $*"; }

mkdir -p "$ROOT/.cache"
exec 9>"$ROOT/.cache/setup.lock"
flock 9   # one setup/build at a time (tests and helpers may call it concurrently)

PY="${PYTHON:-python3}"
if [ ! -x "$VENV/bin/python" ]; then
  say "creating virtual environment $VENV"
  "$PY" -m venv "$VENV"
fi

req_hash=$(sha256sum "$ROOT/requirements.txt" | cut -d' ' -f1)
req_stamp="$VENV/.requirements.sha256"
if [ "$force" = 1 ] || [ "$(cat "$req_stamp" 2>/dev/null)" != "$req_hash" ]; then
  say "installing pinned dependencies (first run takes a few minutes)"
  "$VENV/bin/python" -m pip install --quiet --upgrade 'pip==26.3'
  "$VENV/bin/python" -m pip install --quiet -r "$ROOT/requirements.txt"
  echo "$req_hash" > "$req_stamp"
else
  say "dependencies up to date"
fi

# Rebuild when the set of files or any package manifest changes; with
# --symlink-install, edits to existing Python and YAML files need no rebuild.
src_hash=$(cd "$WS/src" && { find . -type f ! -path '*/__pycache__/*' ! -name '*.pyc' | LC_ALL=C sort; \
  cat ./*/package.xml ./*/setup.py ./*/setup.cfg; } | sha256sum | cut -d' ' -f1)
build_stamp="$WS/install/.source.sha256"
if [ "$force" = 1 ] || [ ! -f "$WS/install/setup.bash" ] || [ "$(cat "$build_stamp" 2>/dev/null)" != "$src_hash" ]; then
  say "building workspace ros_ws/ with colcon"
  (
    # shellcheck disable=SC1091
    source "$VENV/bin/activate"
    cd "$WS"
    colcon build --symlink-install > "$ROOT/.cache/colcon-build.log" 2>&1 \
      || { echo "setup: colcon build failed; see .cache/colcon-build.log" >&2; tail -30 "$ROOT/.cache/colcon-build.log" >&2; exit 1; }
  )
  echo "$src_hash" > "$build_stamp"
else
  say "workspace up to date"
fi
say "ready: source $VENV/bin/activate && source $WS/install/setup.bash"
