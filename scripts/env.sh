# Source me: the venv, the catkin devel space, and a loopback-only ROS network.
_EZ_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$_EZ_ROOT/build/ws/devel/setup.bash"
export PATH="$_EZ_ROOT/.venv/bin:$PATH"
export ROS_IP="${ROS_IP:-127.0.0.1}"
export ROS_HOSTNAME="${ROS_HOSTNAME:-127.0.0.1}"
export ROS_MASTER_URI="${ROS_MASTER_URI:-http://127.0.0.1:11311}"
export PYTHONDONTWRITEBYTECODE=1
unset _EZ_ROOT
