# colcon environment hook of uav_fleet_planner, sourced by install/setup.{sh,bash,zsh}.
# Wheels mode: ROS 2 Jazzy came from the PyPI wheels inside the venv that built this package, so
# put that venv on the environment as scripts/env.sh does: its prefix on AMENT_PREFIX_PATH and
# CMAKE_PREFIX_PATH (messages, `ros2 interface show`, `ros2 pkg list`), its bin/ and this
# package's executables on PATH, its site-packages on PYTHONPATH, its ROS libraries on
# LD_LIBRARY_PATH, and DDS discovery on this host. With a system ROS 2 (the venv that built the
# package holds no ROS packages, or there is none) it changes nothing.
_uav_prepend() {  # NAME VALUE: VALUE first in the colon-separated list NAME, unless already in it
  eval "_uav_now=\${$1:-}"
  case ":$_uav_now:" in
    *":$2:"*) ;;
    *) if [ -n "$_uav_now" ]; then eval "export $1=\"\$2:\$_uav_now\""; else eval "export $1=\"\$2\""; fi ;;
  esac
}
# the interpreter: the last word of the shebang (setup.py writes "#!/usr/bin/env -S --block-signal=... PYTHON")
_uav_python=$(sed -n '1{s/^#!//;s/.* //;p;}' "$COLCON_CURRENT_PREFIX/lib/uav_fleet_planner/planner" 2>/dev/null)
_uav_venv=$(dirname "$(dirname "${_uav_python:-/none/bin/python}")")
if [ -f "$_uav_venv/share/ament_index/resource_index/packages/rclpy" ] && [ -f "$_uav_venv/pyvenv.cfg" ]; then
  _uav_version=$(sed -n 's/^version[_info]* *= *\([0-9]*\.[0-9]*\).*/\1/p' "$_uav_venv/pyvenv.cfg")
  _uav_site="$_uav_venv/lib/python$_uav_version/site-packages"
  _uav_prepend AMENT_PREFIX_PATH "$_uav_venv"
  _uav_prepend CMAKE_PREFIX_PATH "$_uav_venv"
  _uav_prepend PATH "$_uav_venv/bin"
  _uav_prepend PATH "$COLCON_CURRENT_PREFIX/lib/uav_fleet_planner"
  _uav_prepend PYTHONPATH "$_uav_site"
  _uav_prepend LD_LIBRARY_PATH "$_uav_venv/lib"
  for _uav_lib in $(find "$_uav_site" -maxdepth 1 -type d -name 'ros_*.libs' 2>/dev/null | sort); do
    _uav_prepend LD_LIBRARY_PATH "$_uav_lib"
  done
  export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
  # LD_LIBRARY_PATH now holds what the wheels' ros_wheels_bootstrapper .pth would re-exec every
  # Python process to set: tell it so, which halves each start-up
  export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
fi
unset _uav_now _uav_python _uav_venv _uav_version _uav_site _uav_lib
unset -f _uav_prepend
