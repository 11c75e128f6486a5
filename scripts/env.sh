# shellcheck shell=bash
# Source this file to use the workspace in a shell: the venv, ROS 2, the built packages, and the
# project's DDS defaults. scripts/setup.sh must have run once.
#   ROS_DOMAIN_ID (default 42): the project's own domain, so two users' runs do not cross;
#     set it before sourcing to choose another (0-101).
#   ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: discovery stays on this host (the Jazzy successor
#     of ROS_LOCALHOST_ONLY); set it to SUBNET before sourcing for a multi-host graph.
EBOOSTER_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export EBOOSTER_ROOT
_eb_nounset=0; [[ $- == *u* ]] && _eb_nounset=1; set +u
# shellcheck disable=SC1091
source "$EBOOSTER_ROOT/.venv/bin/activate"
if [[ -f /opt/ros/jazzy/setup.bash ]]; then
  # shellcheck disable=SC1091
  source /opt/ros/jazzy/setup.bash
else
  export AMENT_PREFIX_PATH="$EBOOSTER_ROOT/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
fi
# shellcheck disable=SC1091
source "$EBOOSTER_ROOT/install/setup.bash"
(( _eb_nounset )) && set -u
unset _eb_nounset
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# The project's processes talk over UDP, without Fast DDS's shared-memory transport
# (config/dds/loopback_udp.xml says why: a new participant's port could stall a node's loop for
# 333 ms). With the LOCALHOST range that is the profile's loopback-only UDP (rmw_fastrtps makes
# its own transports for LOCALHOST, so the range is handed to the profile); with SUBNET, Fast
# DDS's built-in UDPv4. EBOOSTER_DDS_SHM=1 keeps shared memory; a FASTRTPS_DEFAULT_PROFILES_FILE
# of the user's own is left alone. Other processes (a stock `ros2` shell) need none of it.
if [[ "$RMW_IMPLEMENTATION" == rmw_fastrtps_cpp && "${EBOOSTER_DDS_SHM:-0}" != 1 \
      && -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" ]]; then
  if [[ "$ROS_AUTOMATIC_DISCOVERY_RANGE" == LOCALHOST ]]; then
    export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
    export FASTRTPS_DEFAULT_PROFILES_FILE="$EBOOSTER_ROOT/config/dds/loopback_udp.xml"
  else
    export FASTDDS_BUILTIN_TRANSPORTS=UDPv4
  fi
fi
export PYTHONUNBUFFERED=1
