#!/usr/bin/env bash
# Run every test: the package tests (ros_ws/src/*/test) and the integration tests (tests/).
# Sets the project up first if needed. Exits non-zero on any failure and when no test ran.
#
# Usage: scripts/test.sh [pytest arguments...]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
case "${1:-}" in -h|--help) awk 'NR > 1 && /^#/ {print; next} NR > 1 {exit}' "$0"; exit 0 ;; esac

ensure_setup
activate_env
cd "$ROOT"
paths=(tests)
for d in "$WS"/src/*/test; do [ -d "$d" ] && paths+=("$d"); done
set +e
python -m pytest -p no:cacheprovider "${paths[@]}" "$@"
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  echo "test.sh: pytest collected no tests: that is a failure" >&2
  exit 1
fi
exit "$rc"
