#!/usr/bin/env bash
# The plant and the controllers on two "hosts" joined by a degraded link (issue #7):
#   benchmarks/netem_link.sh [LOSS_PERCENT=10] [DELAY_MS=5] [OUT_DIR]
# Two network namespaces, ns A: plant + recorder, ns B: pressure_controller + inverse_model +
# command_player (the "ADAS stack", 2.5 m/s^2 for 8 s from 25 m/s). DDS discovery runs over
# the link (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, ROS_STATIC_PEERS = the other side's
# address; shared-memory transport off, FASTDDS_BUILTIN_TRANSPORTS=UDPv4, or the processes
# would bypass the link through /dev/shm). The link is a veth pair with `tc netem` where the
# kernel has sch_netem; where it has not (this project's CI VMs), a user-space TUN link
# (benchmarks/tun_link.py) applies the same random loss and constant delay. Every namespace,
# device and process this script creates is removed on exit (trap). Needs root.
# Prints the figures of benchmarks/netem_analyse.py for the recorded bag.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
LOSS="${1:-10}"
DELAY_MS="${2:-5}"
OUT="${3:-${EBOOSTER_RUN_DIR:-$ROOT/.run}/netem-${LOSS}pct-${DELAY_MS}ms}"
[[ $EUID -eq 0 ]] || { echo "[netem] needs root (network namespaces)" >&2; exit 2; }
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
tag="eb$$"
NSA="${tag}a"; NSB="${tag}b"
IPA=10.77.0.1; IPB=10.77.0.2
rm -rf "$OUT"; mkdir -p "$OUT"
LINK_PID=""
cleanup() {
  set +e
  for n in command_player pressure_controller inverse_model; do
    EBOOSTER_RUN_DIR="$OUT/run_b" "$ROOT/scripts/stop_node.sh" "$n" 3 >/dev/null
  done
  for n in plant recorder; do
    EBOOSTER_RUN_DIR="$OUT/run_a" "$ROOT/scripts/stop_node.sh" "$n" 10 >/dev/null
  done
  [[ -n "$LINK_PID" ]] && kill "$LINK_PID" 2>/dev/null && wait "$LINK_PID" 2>/dev/null
  ip link del "${tag}va" 2>/dev/null
  ip netns del "$NSA" 2>/dev/null
  ip netns del "$NSB" 2>/dev/null
}
trap cleanup EXIT INT TERM

ip netns add "$NSA"
ip netns add "$NSB"
for ns in "$NSA" "$NSB"; do
  ip netns exec "$ns" ip link set lo up
  # DDS discovery inside one namespace: multicast on the loopback device.
  ip netns exec "$ns" ip link set lo multicast on
  ip netns exec "$ns" ip route add 224.0.0.0/4 dev lo
done

loss_frac=$(python -c "print($LOSS / 100.0)")
delay_s=$(python -c "print($DELAY_MS / 1000.0)")
ip link add "${tag}va" type veth peer name "${tag}vb"
ip link set "${tag}va" netns "$NSA"
ip link set "${tag}vb" netns "$NSB"
if ip netns exec "$NSA" tc qdisc add dev "${tag}va" root netem delay "${DELAY_MS}ms" \
     loss "${LOSS}%" 2>"$OUT/tc.err"; then
  ip netns exec "$NSB" tc qdisc add dev "${tag}vb" root netem delay "${DELAY_MS}ms" loss "${LOSS}%"
  ip netns exec "$NSA" ip addr add "$IPA/24" dev "${tag}va"
  ip netns exec "$NSB" ip addr add "$IPB/24" dev "${tag}vb"
  ip netns exec "$NSA" ip link set "${tag}va" up
  ip netns exec "$NSB" ip link set "${tag}vb" up
  echo "[netem] link: veth + tc netem (loss ${LOSS} %, delay ${DELAY_MS} ms each way)"
else
  echo "[netem] tc netem unavailable ($(head -c 200 "$OUT/tc.err")); using the user-space TUN link"
  ip netns exec "$NSA" ip link del "${tag}va" 2>/dev/null || true
  coproc LINK { exec python -u "$ROOT/benchmarks/tun_link.py" --dev-a "${tag}ta" \
    --dev-b "${tag}tb" --loss "$loss_frac" --delay "$delay_s" 2>"$OUT/tun_link.log"; }
  LINK_PID=$LINK_PID
  read -r -t 10 ready <&"${LINK[0]}" || true
  [[ "${ready:-}" == ready ]] || { echo "[netem] the TUN link did not start" >&2; exit 1; }
  ip link set "${tag}ta" netns "$NSA"
  ip link set "${tag}tb" netns "$NSB"
  ip netns exec "$NSA" ip addr add "$IPA" peer "$IPB" dev "${tag}ta"
  ip netns exec "$NSB" ip addr add "$IPB" peer "$IPA" dev "${tag}tb"
  ip netns exec "$NSA" ip link set "${tag}ta" up
  ip netns exec "$NSB" ip link set "${tag}tb" up
  echo "[netem] link: user-space TUN (loss ${LOSS} %, delay ${DELAY_MS} ms each way)"
fi

cat > "$OUT/netem_brake.yaml" <<'EOF'
name: netem_brake
description: brake at 2.5 m/s^2 for 8 s from 25 m/s (benchmarks/netem_link.sh)
duration: 14.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 25.0}
acc: {enabled: false, set_speed: 0.0, time_gap: 1.8}
EOF
common=(ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET FASTDDS_BUILTIN_TRANSPORTS=UDPv4
        "ROS_DOMAIN_ID=${ROS_DOMAIN_ID}")
in_a() { ip netns exec "$NSA" env "${common[@]}" ROS_STATIC_PEERS="$IPB" \
           EBOOSTER_RUN_DIR="$OUT/run_a" "$@"; }
in_b() { ip netns exec "$NSB" env "${common[@]}" ROS_STATIC_PEERS="$IPA" \
           EBOOSTER_RUN_DIR="$OUT/run_b" "$@"; }
S="$ROOT/scripts/start_node.sh"
in_b "$S" pressure_controller
in_b "$S" inverse_model
in_a "$S" recorder --ros-args -p "recorder:output:=$OUT/bag"
sleep 4  # discovery over the link
in_b "$S" command_player --decel 2.5 --duration 8 --ros-args -p use_sim_time:=true
in_a "$S" plant --ros-args -p "plant:scenario:=$OUT/netem_brake.yaml"
pid=$(cat "$OUT/run_a/plant.pid")
for _ in $(seq 1 240); do kill -0 "$pid" 2>/dev/null || break; sleep 0.5; done
kill -0 "$pid" 2>/dev/null && echo "[netem] the plant did not finish within 120 s" >&2
sleep 1
EBOOSTER_RUN_DIR="$OUT/run_a" "$ROOT/scripts/stop_node.sh" recorder 10 >/dev/null
python "$ROOT/benchmarks/netem_analyse.py" "$OUT/bag" --label "loss ${LOSS} %, delay ${DELAY_MS} ms"
