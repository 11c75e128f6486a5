#!/usr/bin/env bash
# Stop every node started by start_node.sh (by PID file), the recorder last so the bag is whole.
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
RUN="${EBOOSTER_RUN_DIR:-$ROOT/.run}"
for n in plant command_player emergency_brake acc_planner inverse_model pressure_controller recorder; do
  [[ -f "$RUN/$n.pid" ]] && "$ROOT/scripts/stop_node.sh" "$n" 5
done
exit 0
