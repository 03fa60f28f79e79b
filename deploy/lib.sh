# Shared by the deploy/ scripts (sourced, not run).
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir=${SPIKESERVO_BUILD_DIR:-$root/build}
run_dir=${SPIKESERVO_RUN_DIR:-$root/run}
all_services=(physics expert camera snn_inference snn_learner)

die() { echo "$(basename "$0"): $*" >&2; exit 1; }
say() { echo "[$(basename "$0" .sh)] $*"; }

domain_id() { echo "${SPIKESERVO_DOMAIN:-${ROS_DOMAIN_ID:-0}}"; }

is_service() {
  local s
  for s in "${all_services[@]}"; do [ "$s" = "$1" ] && return 0; done
  return 1
}

# pid of a service from its pid file, if that process is still alive
live_pid() {
  local f="$run_dir/$1.pid" pid
  [ -f "$f" ] || return 1
  pid=$(cat "$f")
  [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null && echo "$pid"
}
