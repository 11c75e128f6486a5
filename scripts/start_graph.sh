#!/usr/bin/env bash
# Start the whole graph on a scenario, recorded to a bag:
#   scripts/start_graph.sh SCENARIO BAG_DIR [--no-record]
# Starts recorder, pressure_controller, inverse_model, acc_planner (when the scenario enables
# ACC), command_player (when the scenario has commands) and the plant last (it owns the clock).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
scenario="${1:?usage: start_graph.sh SCENARIO BAG_DIR}"
bag="${2:?usage: start_graph.sh SCENARIO BAG_DIR}"
record=1; [[ "${3:-}" == "--no-record" ]] && record=0
S="$ROOT/scripts"
file="$scenario"; [[ -f "$file" ]] || file="$ROOT/config/scenarios/$scenario.yaml"
[[ -f "$file" ]] || { echo "[start_graph] no scenario $scenario" >&2; exit 2; }
acc=$(grep -Eq '^acc:.*enabled: *true' "$file" && echo 1 || echo 0)
cmds=$(grep -Eq '^commands:' "$file" && echo 1 || echo 0)
if (( record )); then "$S/start_node.sh" recorder --ros-args -p "recorder:output:=$bag"; fi
"$S/start_node.sh" pressure_controller
"$S/start_node.sh" inverse_model
(( acc )) && "$S/start_node.sh" acc_planner
(( cmds )) && "$S/start_node.sh" command_player --scenario "$scenario"
sleep 2  # let discovery settle before the clock starts
"$S/start_node.sh" plant --ros-args -p "plant:scenario:=$scenario"
