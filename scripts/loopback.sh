#!/usr/bin/env bash
# Run a command in the workspace environment with all DDS traffic on loopback:
# ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST always, and inside a network namespace that has only
# loopback when this machine allows it (root + unshare); UAV_NO_NETNS=1 skips the namespace.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
# shellcheck disable=SC1091
set +u; . scripts/env.sh; set -u
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$((1 + $$ % 100))}
if [ "${UAV_NO_NETNS:-0}" != 1 ] && command -v unshare >/dev/null 2>&1 && command -v ip >/dev/null 2>&1 &&
  unshare -n true >/dev/null 2>&1; then
  exec unshare -n bash -c 'ip link set lo up && exec "$@"' loopback "$@"
fi
echo "loopback.sh: no network namespace here; DDS limited by ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST only" >&2
exec "$@"
