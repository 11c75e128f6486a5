#!/usr/bin/env bash
# Start the whole graph on a scenario, recorded to a bag:
#   scripts/start_graph.sh SCENARIO BAG_DIR [--no-record] [--lockstep] [--params FILE]
#                          [-- PLANT_ROS_ARGS...]
# Starts recorder, pressure_controller, inverse_model, acc_planner (when the scenario enables
# ACC, with the scenario's set speed and time gap), emergency_brake (when it enables emergency),
# command_player (when the scenario has commands) and the plant last (it owns the clock).
# --lockstep: the plant advances sim time only when every node has answered the last tick
# (deterministic, as fast as the machine allows; sim time starts at 2026-01-01T00:00:00Z).
# --params FILE: a params overlay (a ROS 2 params file with sections for some of plant,
# pressure_controller, inverse_model, ...; e.g. from python -m ebooster_tools.identify), given
# to every node after its own params file; checked first (an unknown node or key: exit 2).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
usage="usage: start_graph.sh SCENARIO BAG_DIR [--no-record] [--lockstep] [--params FILE] [-- PLANT_ROS_ARGS]"
scenario="${1:?$usage}"
bag="${2:?$usage}"
shift 2
record=1; lockstep=0; plant_extra=(); overlay=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --no-record) record=0 ;;
    --lockstep) lockstep=1 ;;
    --params) shift; [[ -f "${1:-}" ]] || { echo "[start_graph] --params: no file '${1:-}'" >&2; exit 2; }
              overlay=(--params-file "$(cd "$(dirname "$1")" && pwd)/$(basename "$1")") ;;
    --) shift; plant_extra=("$@"); break ;;  # e.g. -p plant:stats_file:=timing.json
    *) echo "[start_graph] unknown option $1; $usage" >&2; exit 2 ;;
  esac
  shift
done
S="$ROOT/scripts"
file="$scenario"; [[ -f "$file" ]] || file="$ROOT/config/scenarios/$scenario.yaml"
[[ -f "$file" ]] || { echo "[start_graph] no scenario $scenario" >&2; exit 2; }
# shellcheck disable=SC1091
source "$S/env.sh"
# Validates the file (exit 2 with the reason) and sets acc, emergency, cmds, set_speed, time_gap.
summary="$(python -m ebooster_common.scenario --shell "$file")" || exit 2
eval "$summary"
if (( ${#overlay[@]} )); then
  python -m ebooster_tools.offline --config "$ROOT/config" --params "${overlay[1]}" --check-params \
    >&2 || exit 2
fi
peers=()
start() {  # start NODE [program args]: with its lockstep flag when asked
  local node="$1"; shift
  local prog=() ros=()
  while [[ $# -gt 0 && "$1" != "--ros-args" ]]; do prog+=("$1"); shift; done
  [[ $# -gt 0 ]] && { shift; ros=("$@"); }
  ros+=("${overlay[@]}")
  (( lockstep )) && ros+=(-p "$node:lockstep:=true")
  peers+=("$node")
  "$S/start_node.sh" "$node" "${prog[@]}" --ros-args "${ros[@]}"
}
# Real-time runs: the loop threads (not the middleware's) of the 1 kHz pair (plant, controller)
# at SCHED_FIFO priority 20 where allowed (EBOOSTER_RT_PRIORITY=0 turns it off), each on a CPU
# of its own when there are two: the plant's on the last CPU the graph may use, the
# controller's on the one before (EBOOSTER_PIN_LOOPS=0: no pinning). The 100 Hz / 50 Hz chain
# (inverse model, ACC planner, emergency brake) at normal priority with nice -10 where allowed:
# real-time threads have a budget of 95 % of each CPU, and a CPU over it stops them all for up
# to 50 ms (ebooster_common/realtime.py). The recorder too runs at nice -10: at nice 0 beside a
# loaded machine's other processes it kept 57-63 % of the 1 kHz samples, at -10 95 %. The
# command player stays at normal priority; lockstep runs need none of it.
rt="${EBOOSTER_RT_PRIORITY-20}"; (( lockstep )) && rt=0
chain_nice=0; (( rt > 0 )) && chain_nice=-10
pin=0; (( rt > 0 )) && [[ "${EBOOSTER_PIN_LOOPS:-1}" != 0 ]] && pin=1
# EBOOSTER_LOOP_CPUS=LIST (e.g. 1 or 0,2-3): the 1 kHz pair's processes on those CPUs, every
# other node on the rest. Prints the rest ("-": all) and the pair's loop CPUs ("-": none).
loop_cpus="${EBOOSTER_LOOP_CPUS:-}"
read -r rest_cpus plant_cpu ctrl_cpu < <(python - "$loop_cpus" "$pin" <<'PY' || echo "error"
import os, sys
spec, pin = sys.argv[1], sys.argv[2] == "1"
mine = os.sched_getaffinity(0)
loop = set()
try:
    for part in filter(None, spec.split(",")):
        lo, _, hi = part.partition("-")
        loop.update(range(int(lo), int(hi or lo) + 1))
except ValueError:
    sys.exit(f"[start_graph] EBOOSTER_LOOP_CPUS={spec!r}: not a CPU list (e.g. 1 or 0,2-3)")
if spec and (not loop <= mine or not mine - loop):
    sys.exit(
        f"[start_graph] EBOOSTER_LOOP_CPUS={spec!r}: must name some, not all, of the "
        f"CPUs this may use ({','.join(map(str, sorted(mine)))})"
    )
rest = ",".join(str(c) for c in sorted(mine - loop)) if spec else "-"
pair = sorted(loop or mine)
print(rest, *((pair[-1], pair[-2]) if pin and len(pair) >= 2 else ("-", "-")))
PY
)
[[ "$rest_cpus" == error || -z "$rest_cpus" ]] && exit 2
[[ "$rest_cpus" == - ]] && rest_cpus=""
[[ "$plant_cpu" == - ]] && plant_cpu=""
[[ "$ctrl_cpu" == - ]] && ctrl_cpu=""
export EBOOSTER_CPUS="$rest_cpus"
if (( record )); then
  EBOOSTER_RT_PRIORITY=0 EBOOSTER_NICE="$chain_nice" start recorder --ros-args \
    -p "recorder:output:=$bag"
fi
# EBOOSTER_NVM_DIR=DIR: the controller keeps its learned PV model in DIR/pv_model.json across
# runs, as an ECU's non-volatile memory does (off by default: every run starts from the
# configured model, so lockstep runs stay identical).
ctrl_args=()
if [[ -n "${EBOOSTER_NVM_DIR:-}" ]]; then
  mkdir -p "$EBOOSTER_NVM_DIR"
  nvm="$(cd "$EBOOSTER_NVM_DIR" && pwd)/pv_model.json"
  ctrl_args=(--ros-args -p "pressure_controller:monitor.adaptation.store:=$nvm")
fi
EBOOSTER_CPUS="$loop_cpus" EBOOSTER_LOOP_CPU="$ctrl_cpu" EBOOSTER_RT_PRIORITY="$rt" \
  start pressure_controller "${ctrl_args[@]}"
EBOOSTER_RT_PRIORITY=0 EBOOSTER_NICE="$chain_nice" start inverse_model
if (( acc )); then
  EBOOSTER_RT_PRIORITY=0 EBOOSTER_NICE="$chain_nice" start acc_planner --ros-args \
    -p "acc_planner:set_speed:=$set_speed" -p "acc_planner:time_gap:=$time_gap"
fi
if (( emergency )); then
  EBOOSTER_RT_PRIORITY=0 EBOOSTER_NICE="$chain_nice" start emergency_brake
fi
if (( cmds )); then EBOOSTER_RT_PRIORITY=0 start command_player --scenario "$scenario"; fi
plant_args=(-p "plant:scenario:=$scenario" "${overlay[@]}" "${plant_extra[@]}")
if (( ! lockstep )); then
  # Real time: the clock starts once the controller can answer the first sample (before
  # that, the HCU backup would brake the first 0.3-2 s on fluid from the reservoir).
  plant_args+=(-p plant:start_after_commanding:=pressure_controller)
fi
if (( lockstep )); then
  # The plant's hand-shake waits for every peer to answer its pre-roll tick.
  list="$(IFS=,; echo "${peers[*]}")"
  plant_args+=(-p plant:lockstep:=true -p "plant:lockstep_peers:=$list"
               -p plant:real_time:=false -p plant:epoch:=1767225600.0)
fi
# The clock starts when every node is up and the recorder has subscribed to their topics, not
# after a fixed pause: on a loaded machine the recorder (normal priority, the others under
# SCHED_FIFO) came up to 11 s after a 2 s pause, and that much of the run was not recorded; in
# lockstep an answered pre-roll tick and 2 s of settling did not prove it either (the recorder
# finds topics by polling: one of two lockstep runs missed the inverse model's first
# /ebooster/pressure_target). The plant itself then waits for the recorder to subscribe to its
# own topics.
rec=()
if (( record )); then
  rec=(--recorder recorder)
  plant_args+=(-p plant:start_after_subscribed:=recorder)
fi
if ! python -m ebooster_tools.wait_nodes --timeout 60 "${rec[@]}" "${peers[@]}"; then
  echo "[start_graph] starting the plant without them" >&2
fi
EBOOSTER_CPUS="$loop_cpus" EBOOSTER_LOOP_CPU="$plant_cpu" EBOOSTER_RT_PRIORITY="$rt" \
  "$S/start_node.sh" plant --ros-args \
  "${plant_args[@]}"
