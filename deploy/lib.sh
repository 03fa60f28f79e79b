# Shared by the deploy/ scripts (sourced, not run).
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir=${SPIKESERVO_BUILD_DIR:-$root/build}
run_dir=${SPIKESERVO_RUN_DIR:-$root/run}
all_services=(physics expert camera snn_inference snn_learner viewer)
# Started by up.sh on request only: the Fast DDS discovery server of the multi-host profile.
extra_services=(discovery)

die() { echo "$(basename "$0"): $*" >&2; exit 1; }
say() { echo "[$(basename "$0" .sh)] $*"; }

domain_id() { echo "${SPIKESERVO_DOMAIN:-${ROS_DOMAIN_ID:-0}}"; }

is_service() {
  local s
  for s in "${all_services[@]}" "${extra_services[@]}"; do [ "$s" = "$1" ] && return 0; done
  return 1
}

# Placement: SPIKESERVO_PLACE_<NAME> (NAME = a service, DISCOVERY or CLI) names the network
# namespace that stands in for that part's host on this machine. Sets the global array
# `host_prefix` to the command prefix that runs there (empty: this host's own network).
place() {
  local var ns
  var="SPIKESERVO_PLACE_$(echo "$1" | tr '[:lower:]' '[:upper:]')"
  ns=${!var:-}
  host_prefix=()
  [ -n "$ns" ] || return 0
  ip netns pids "$ns" >/dev/null 2>&1 || die "$1 is placed on network namespace '$ns', which does not exist (deploy/netns.sh up)"
  host_prefix=(ip netns exec "$ns")
}

# Secure profiles (spikeservo_secure*) load a keystore (docs/security.md). The deploy scripts
# default SPIKESERVO_SECURITY_DIR to make-certs.sh's default output, so that a set started with
# sudo (which drops the caller's environment) finds it too.
secure_profile() { [[ "${SPIKESERVO_DDS_PROFILE:-}" == spikeservo_secure* ]]; }

# Checks, before anything starts, what the profile in SPIKESERVO_DDS_PROFILE needs from the
# environment (`from` names where the settings came from, for the messages): a keystore for a
# secure profile (exported as an absolute path), the host list of the secure multi-host profile.
check_profile_environment() {
  local from=$1 profile=${SPIKESERVO_DDS_PROFILE:-spikeservo_local} dir
  if secure_profile; then
    dir=${SPIKESERVO_SECURITY_DIR:-$root/run/security}
    [ -d "$dir" ] || die "profile $profile uses DDS-Security, but there is no keystore at $dir (make one with deploy/security/make-certs.sh, or set SPIKESERVO_SECURITY_DIR)"
    SPIKESERVO_SECURITY_DIR=$(cd "$dir" && pwd)
    export SPIKESERVO_SECURITY_DIR
  fi
  # The hosts are not in the XML: spikeservo/dds/peers.cpp reads them from SPIKESERVO_PEERS.
  if [ "$profile" = spikeservo_secure_peers ] && [ -z "${SPIKESERVO_PEERS:-}" ]; then
    die "$from sets SPIKESERVO_DDS_PROFILE=$profile, which finds the other hosts in SPIKESERVO_PEERS, but SPIKESERVO_PEERS is not set: list every host's IPv4 address, e.g. SPIKESERVO_PEERS=10.0.0.1,10.0.0.2 (deploy/multihost/netns-3-hosts-secure.env)"
  fi
  return 0
}

# The placement and discovery settings up.sh --hosts recorded in the run directory, so that
# status.sh and swap.sh reach the same set.
load_hosts() {
  [ -f "$run_dir/hosts.env" ] || return 0
  set -a
  source "$run_dir/hosts.env"
  set +a
}

# The operator CLI, on the CLI's host.
cli() {
  place cli
  "${host_prefix[@]}" "$build_dir/bin/spikeservo" "$@"
}

# Whether any service of the run directory is still running.
any_live_service() {
  local f
  for f in "$run_dir"/*.pid; do
    [ -e "$f" ] && live_pid "$(basename "$f" .pid)" >/dev/null && return 0
  done
  return 1
}

# pid of a service from its pid file, if that process is still alive
live_pid() {
  local f="$run_dir/$1.pid" pid
  [ -f "$f" ] || return 1
  pid=$(cat "$f")
  [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null || return 1
  # A killed process that nobody reaped yet (a zombie) still answers kill -0, but is gone.
  [ "$(awk '{print $3}' "/proc/$pid/stat" 2>/dev/null)" != Z ] || return 1
  echo "$pid"
}

# Records in $run_dir/<service>.shm the Fast DDS shared-memory files the service (and its
# children: the discovery server's watcher) maps now: its own segment and its peers', all on this
# set's domain. down.sh's shm_clean.sh removes only such recorded files, and this domain's ports,
# once nobody holds them. A file name is recorded once.
record_shm() {
  local svc=$1 pid list="$run_dir/$1.shm" p
  pid=$(live_pid "$svc") || return 0
  {
    [ -f "$list" ] && cat "$list"
    for p in "$pid" $(pgrep -P "$pid" 2>/dev/null); do
      grep -o '/dev/shm/fast[^ ]*' "/proc/$p/maps" 2>/dev/null | sed 's|^/dev/shm/||; s/_el$//; s/_sl$//' | grep -v '^sem\.' || true
    done
  } | sort -u > "$list.tmp"
  mv "$list.tmp" "$list"
}

