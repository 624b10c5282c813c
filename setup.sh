# Source me (bash): `source setup.sh` gives a shell where every pitch_sim node and tool
# runs by name: the venv activated and the colcon workspace ros2_ws/install sourced.
_pitch_root=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
if [ ! -f "$_pitch_root/ros2_ws/install/setup.bash" ]; then
  echo "setup.sh: the workspace is not built yet; run 'make build' in $_pitch_root first." >&2
  return 1 2>/dev/null || exit 1
fi
. "$_pitch_root/.venv/bin/activate"
export AMENT_PREFIX_PATH=$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}
# colcon's generated scripts reference unset variables; don't let `set -u` callers trip on them.
_pitch_had_u=0; case $- in *u*) _pitch_had_u=1; set +u;; esac
. "$_pitch_root/ros2_ws/install/setup.bash"
[ $_pitch_had_u = 1 ] && set -u
export PATH="$_pitch_root/ros2_ws/install/pitch_sim_pkg/lib/pitch_sim_pkg:$PATH"
export PITCH_SIM_ROOT=$_pitch_root
unset _pitch_root _pitch_had_u
