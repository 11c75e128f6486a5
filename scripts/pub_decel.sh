#!/usr/bin/env bash
# Publish a constant deceleration request into a running graph, as another ADAS stack would:
#   scripts/pub_decel.sh DECEL_MPS2 [DURATION_S]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
exec "$ROOT/install/ebooster_tools/lib/ebooster_tools/command_player" --decel "${1:?decel}" \
  --duration "${2:-3}" --ros-args -p use_sim_time:=true
