#!/usr/bin/env bash
# Start one node of the graph in the background, with its params file and sim time.
#   scripts/start_node.sh NODE [extra --ros-args ...]
# NODE: plant | inverse_model | pressure_controller | acc_planner | emergency_brake | recorder |
#       command_player
# Writes .run/NODE.pid and logs to .run/logs/NODE.log. EBOOSTER_RUN_DIR overrides .run.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
node="${1:?usage: start_node.sh NODE [args]}"; shift
RUN="${EBOOSTER_RUN_DIR:-$ROOT/.run}"
mkdir -p "$RUN/logs"
pidf="$RUN/$node.pid"
if [[ -f "$pidf" ]] && kill -0 "$(cat "$pidf")" 2>/dev/null; then
  echo "[start_node] $node already runs (pid $(cat "$pidf"))" >&2; exit 1
fi
case "$node" in
  plant) pkg=ebooster_plant; exe=plant ;;
  inverse_model|pressure_controller) pkg=ebooster_control; exe=$node ;;
  acc_planner|emergency_brake) pkg=acc_planner; exe=$node ;;
  recorder|command_player) pkg=ebooster_tools; exe=$node ;;
  *) echo "[start_node] unknown node '$node'" >&2; exit 2 ;;
esac
exe_path="$ROOT/install/$pkg/lib/$pkg/$exe"
params=()
[[ -f "$ROOT/config/$node.yaml" ]] && params=(--params-file "$ROOT/config/$node.yaml")
# Extra arguments before a literal --ros-args go to the program (command_player's options).
prog_args=(); ros_args=()
while [[ $# -gt 0 && "$1" != "--ros-args" ]]; do prog_args+=("$1"); shift; done
[[ $# -gt 0 ]] && { shift; ros_args=("$@"); }
export EBOOSTER_CONFIG="$ROOT/config"
cd "$ROOT"
# EBOOSTER_RT_PRIORITY=N (1-99): the node runs its loop thread under SCHED_FIFO priority N, as
# a real-time deployment would, the middleware's receptions below it (ebooster_common/realtime.py
# says why). It needs the right to (root or CAP_SYS_NICE); without it the node runs normally
# and says so. EBOOSTER_LOOP_CPU=N: that loop thread on CPU N only. EBOOSTER_NICE=N (-20-19):
# the whole node at that nice value (a negative one where allowed). start_graph.sh sets them in
# real-time runs: FIFO 20 on a CPU each for the plant and the controller, nice -10 for the
# inverse model, the ACC planner and the emergency brake.
sched=()
export EBOOSTER_RT_PRIORITY="${EBOOSTER_RT_PRIORITY:-0}"
if [[ "$EBOOSTER_RT_PRIORITY" != 0 ]] && ! chrt -f "$EBOOSTER_RT_PRIORITY" true 2>/dev/null; then
  echo "[start_node] $node: no right to SCHED_FIFO here; normal scheduling" >&2
fi
nice_val="${EBOOSTER_NICE:-0}"
if [[ "$nice_val" != 0 ]]; then
  if nice -n "$nice_val" true 2>/dev/null && [[ "$(nice -n "$nice_val" nice)" == "$nice_val" ]]; then
    sched=(nice -n "$nice_val")
  else
    echo "[start_node] $node: no right to nice $nice_val here; nice 0" >&2
  fi
fi
# EBOOSTER_CPUS=LIST (taskset syntax, e.g. 1 or 0,2-3): keep the node (all its threads) on
# those CPUs; start_graph.sh sets it from EBOOSTER_LOOP_CPUS.
if [[ -n "${EBOOSTER_CPUS:-}" ]]; then
  taskset -c "$EBOOSTER_CPUS" true 2>/dev/null \
    || { echo "[start_node] $node: cannot run on CPUs '$EBOOSTER_CPUS'" >&2; exit 2; }
  sched+=(taskset -c "$EBOOSTER_CPUS")
fi
nohup "${sched[@]}" "$exe_path" "${prog_args[@]}" --ros-args -p use_sim_time:=true \
  "${params[@]}" "${ros_args[@]}" > "$RUN/logs/$node.log" 2>&1 &
echo $! > "$pidf"
echo "[start_node] $node started (pid $!, log $RUN/logs/$node.log)"
