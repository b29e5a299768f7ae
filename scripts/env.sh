# Source me: the workspace environment for tests, the demo and the CLI.
# DDS stays on this machine: Jazzy's discovery range is LOCALHOST unless the caller set one.
_uav_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ -z "${ROS_DISTRO:-}" ] || [ "$ROS_DISTRO" != jazzy ] || ! python3 -c 'import rclpy' >/dev/null 2>&1; then
  export VIRTUAL_ENV=$_uav_root/.venv AMENT_PREFIX_PATH=$_uav_root/.venv CMAKE_PREFIX_PATH=$_uav_root/.venv
fi
# .venv's tools, and the package's executables (planner, uav_proxy, coordinator, sim_clock, uav-fleet)
export PATH=$_uav_root/install/uav_fleet_planner/lib/uav_fleet_planner:$_uav_root/.venv/bin:$PATH
# shellcheck disable=SC1091
. "$_uav_root/install/setup.bash"
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
unset _uav_root
