#!/usr/bin/env bash
# Run one simulation through the ROS graph: every node its own process, own DDS domain,
# localhost-only discovery; record a bag; wait for the plant; stop the rest with SIGINT.
#
# Usage: scripts/run_sim.sh [options]
#   --controller pd|ct        controller node (default ct)
#   --trajectory suture|step  reference kind (default suture)
#   --preset default|seed     model + path preset (default default)
#   --time-law cubic|rest_at_corners   suture timing (default cubic)
#   --tf S                    path duration t_f (default 10)
#   --wn HZ                   natural frequency in Hz (default 50)
#   --zeta Z                  damping ratio (default 1)
#   --mode lockstep|realtime  time model (default lockstep)
#   --duration S              simulated time (default t_f + 0.5 for suture, t_f for step)
#   --mass-scale S            computed-torque estimate mass scale (default 1)
#   --torque-noise P          torque noise power (N m)^2 s (default 0)
#   --q0 Q1 Q2 Q3             initial joint position
#   --step-target Q1 Q2 Q3    step reference target
#   --storage mcap|sqlite3    bag storage (default mcap)
#   --no-record               do not start the recorder
#   --set NODE.PARAM=VALUE    override one node parameter (YAML value), repeatable
#   --out DIR                 output directory (default runs/<controller>_<trajectory>_<time>)
#   --domain-id N             ROS_DOMAIN_ID (default: a free-looking one from 100..199)
# Exit status: 0 when every node ended cleanly, else non-zero naming the failed node(s).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"

args=("$@")
out=""; domain=""; controller="ct"; trajectory="suture"; record=1
i=0
while [ $i -lt ${#args[@]} ]; do
  a="${args[$i]}"
  case "$a" in
    -h|--help) awk 'NR > 1 && /^#/ {print; next} NR > 1 {exit}' "$0"; exit 0 ;;
    --out) out="${args[$((i+1))]}"; i=$((i+2)); continue ;;
    --domain-id) domain="${args[$((i+1))]}"; i=$((i+2)); continue ;;
    --controller) controller="${args[$((i+1))]}" ;;
    --trajectory) trajectory="${args[$((i+1))]}" ;;
    --no-record) record=0 ;;
  esac
  i=$((i+1))
done
# drop --out/--domain-id from what run_config sees
pass=()
i=0
while [ $i -lt ${#args[@]} ]; do
  case "${args[$i]}" in --out|--domain-id) i=$((i+2)); continue ;; esac
  pass+=("${args[$i]}"); i=$((i+1))
done

ensure_setup
activate_env
[ -n "$out" ] || out="$ROOT/runs/${controller}_${trajectory}_$(date +%Y%m%d-%H%M%S)"
mkdir -p "$out/logs"
out="$(cd "$out" && pwd)"
[ -n "$domain" ] || domain=$(( 100 + ($$ % 100) ))
export ROS_DOMAIN_ID="$domain"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST

controller_node=$(python -m davinci_experiments.run_config --out "$out" "${pass[@]}") || {
  echo "run_sim: bad options (see --help)" >&2; exit 2; }

declare -A pids=()
start() {   # start <package> <executable>
  local pkg="$1" exe="$2"
  "$WS/install/$pkg/lib/$pkg/$exe" --ros-args --params-file "$out/params/$exe.yaml" \
    > "$out/logs/$exe.log" 2>&1 &
  pids[$exe]=$!
}
stop_all() {
  for n in "${!pids[@]}"; do kill -INT "${pids[$n]}" 2>/dev/null || true; done
}
trap 'echo "run_sim: interrupted" >&2; stop_all; wait; exit 130' INT TERM

[ "$record" = 1 ] && start davinci_experiments recorder_node
start davinci_trajectory trajectory_node
start davinci_control "$controller_node"
start davinci_dynamics plant_node
echo "run_sim: domain $domain, nodes ${!pids[*]}, output $out"

set +e
# Wait for the plant; if another node dies first, stop the run at once and name it.
failed=()
while kill -0 "${pids[plant_node]}" 2>/dev/null; do
  for n in "${!pids[@]}"; do
    [ "$n" = plant_node ] && continue
    if ! kill -0 "${pids[$n]}" 2>/dev/null; then
      wait "${pids[$n]}"; rc=$?
      failed+=("$n (exit $rc before the plant finished)")
      unset "pids[$n]"
      kill -INT "${pids[plant_node]}" 2>/dev/null
    fi
  done
  sleep 0.2
done
wait "${pids[plant_node]}"; plant_rc=$?
# Give the last messages a moment, then stop the others (the recorder last).
sleep 0.3
[ "$plant_rc" -eq 0 ] || failed+=("plant_node (exit $plant_rc)")
for n in trajectory_node "$controller_node" recorder_node; do
  [ -n "${pids[$n]:-}" ] || continue
  kill -INT "${pids[$n]}" 2>/dev/null
  for _ in $(seq 100); do kill -0 "${pids[$n]}" 2>/dev/null || break; sleep 0.1; done
  if kill -0 "${pids[$n]}" 2>/dev/null; then
    kill -TERM "${pids[$n]}" 2>/dev/null; sleep 1; kill -KILL "${pids[$n]}" 2>/dev/null
    failed+=("$n (did not stop on SIGINT)")
  fi
  wait "${pids[$n]}"; rc=$?
  [ "$rc" -eq 0 ] || failed+=("$n (exit $rc)")
done
set -e
if [ ${#failed[@]} -gt 0 ]; then
  echo "run_sim: FAILED: ${failed[*]}; logs in $out/logs" >&2
  for f in "${failed[@]}"; do n="${f%% *}"; echo "--- $n.log (last lines)" >&2; tail -5 "$out/logs/$n.log" >&2; done
  exit 1
fi
echo "run_sim: done; bag: $out/bag"
