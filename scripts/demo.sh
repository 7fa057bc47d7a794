#!/usr/bin/env bash
# `make demo`: the main job (see README). Runs scripts/mission.py when the full stack (launch/mission.launch) is present,
# otherwise the foundation check (robot_state_publisher publishes the rover's tf tree).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
source scripts/env.sh
if [ -f launch/mission.launch ] && [ -f launch/navigation.launch ]; then
  exec python scripts/mission.py "$@"
fi
echo "[demo] full stack not present yet: checking the tf tree from launch/description.launch"
rostest --text tests/ros/description.test | grep -E "RESULT|Ran "
