#!/usr/bin/env bash
# Idempotent set-up on a fresh Debian 12 machine: Debian ROS packages, a venv with pinned PyPI packages,
# and a catkin workspace (build/.catkin_ws) that links this repo as its src package. A second run takes seconds.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
VENV="$ROOT/.venv"
WS="$ROOT/build/.catkin_ws"   # src/ links back to this repo, so the workspace must be skipped by both of ROS's
                              # file searches: roslib (roslaunch pkg file) prunes dot-dirs, rosrun skips build/

log() { echo "[setup] $*"; }

# 1. Debian packages (only what is missing; apt-get update only when something is).
mapfile -t PKGS < <(grep -v '^\s*#' scripts/apt-packages.txt | sed '/^\s*$/d')
MISSING=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || MISSING+=("$p")
done
if [ ${#MISSING[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  log "installing ${#MISSING[@]} Debian packages: ${MISSING[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${MISSING[@]}" >/dev/null
fi

# 2. venv on Debian's Python 3.11 (the only one that imports rospy), with system site packages.
if [ ! -x "$VENV/bin/python" ]; then
  log "creating venv $VENV"
  /usr/bin/python3 -m venv --system-site-packages "$VENV"
fi
STAMP="$VENV/.requirements.sha"
WANT="$(sha256sum requirements.txt | cut -d' ' -f1)"
if [ "$(cat "$STAMP" 2>/dev/null)" != "$WANT" ]; then
  log "pip installing requirements.txt"
  "$VENV/bin/pip" install -q --disable-pip-version-check -r requirements.txt
  echo "$WANT" > "$STAMP"
fi

# 3. catkin workspace with this repo as src/ezrassor_autonomy.
mkdir -p "$WS/src"
if [ ! -L "$WS/src/ezrassor_autonomy" ]; then
  rm -rf "$WS/src/ezrassor_autonomy"
  ln -s "$ROOT" "$WS/src/ezrassor_autonomy"
fi
log "catkin_make"
( cd "$WS" && catkin_make -DPYTHON_EXECUTABLE="$VENV/bin/python" -DCMAKE_BUILD_TYPE=Release >"$WS/catkin_make.log" 2>&1 ) \
  || { tail -40 "$WS/catkin_make.log"; echo "[setup] catkin_make failed (log: $WS/catkin_make.log)"; exit 1; }
log "ready: source scripts/env.sh"
