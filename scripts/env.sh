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
export PYTHONUNBUFFERED=1
