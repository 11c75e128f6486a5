#!/usr/bin/env bash
# Stop one node started by start_node.sh: SIGINT, then SIGTERM, then SIGKILL, by its PID file.
#   scripts/stop_node.sh NODE [timeout_s]
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
RUN="${EBOOSTER_RUN_DIR:-$ROOT/.run}"
node="${1:?usage: stop_node.sh NODE [timeout_s]}"
timeout="${2:-5}"
pidf="$RUN/$node.pid"
[[ -f "$pidf" ]] || { echo "[stop_node] $node: no pid file"; exit 0; }
pid="$(cat "$pidf")"
alive() { kill -0 "$pid" 2>/dev/null; }
if alive; then
  for sig in INT TERM KILL; do
    kill -s "$sig" "$pid" 2>/dev/null || true
    for _ in $(seq 1 $((timeout * 10))); do alive || break; sleep 0.1; done
    alive || break
    echo "[stop_node] $node did not stop on SIG$sig"
  done
fi
rm -f "$pidf"
echo "[stop_node] $node stopped"
