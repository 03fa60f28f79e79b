#!/usr/bin/env bash
# Starts services, each as its own process, and returns once they have discovered each other.
#
#   deploy/up.sh [--run-dir D] [--timeout S] [service ...]   (default: physics expert camera)
#   deploy/up.sh train                  physics (waiting for the camera), camera, expert, snn_inference, snn_learner
#   deploy/up.sh fly-expert             physics, camera, expert; the expert selected
#   deploy/up.sh fly-snn --weights W    physics, camera, expert, snn_inference flying W; the SNN selected
#
#   deploy/up.sh --workers N ...        N worker sets (N = 1..8): each service but snn_learner once per
#                                       worker, in namespace w1..wN, logs and pid files in D/w1..D/wN;
#                                       SPIKESERVO_PLACE_W<i>=NETNS places worker i's services (with
#                                       --hosts: whole workers on hosts). N = 1 is the set without one.
#   deploy/up.sh --hosts FILE ...       multi-host: profile, placement and peers or discovery server
#                                       from FILE (e.g. deploy/multihost/netns-3-hosts-secure.env;
#                                       docs/deployment.md)
#
# Logs and pid files go to the run directory (--run-dir, $SPIKESERVO_RUN_DIR, default run/).
# The DDS domain is $SPIKESERVO_DOMAIN (else $ROS_DOMAIN_ID, else 0). Extra arguments for one
# service come from $SPIKESERVO_ARGS_<SERVICE>, e.g.
#   SPIKESERVO_ARGS_PHYSICS="--set lockstep.command_deadline_s=0.05" deploy/up.sh
# Multi-host: the service `discovery` is a Fast DDS discovery server listening on
# $SPIKESERVO_DISCOVERY_SERVER (ip:port); SPIKESERVO_PLACE_<SERVICE>=NETNS runs a service (or
# DISCOVERY, or CLI for the readiness check) inside a network namespace standing in for a host.
# Secure profiles (spikeservo_secure*) load the keystore $SPIKESERVO_SECURITY_DIR (default
# run/security); spikeservo_secure_peers has no server and finds the hosts in $SPIKESERVO_PEERS.
set -euo pipefail
source "$(dirname "$0")/lib.sh"

timeout=20
workers=1
services=()
profile=
weights=
hosts_file=
while [ $# -gt 0 ]; do
  case "$1" in
    --run-dir) run_dir=$2; shift 2 ;;
    --timeout) timeout=$2; shift 2 ;;
    --workers) [ $# -ge 2 ] || die "--workers needs a count (1 to 8)"; workers=$2; shift 2 ;;
    --weights) weights=$2; shift 2 ;;
    --hosts) [ -f "$2" ] || die "no hosts file $2"
             hosts_file=$2; set -a; source "$2"; set +a; shift 2 ;;
    -h|--help) sed -n '2,25p' "$0"; exit 0 ;;
    -*) die "unknown option $1" ;;
    train|fly-expert|fly-snn) profile=$1; shift ;;
    *) is_service "$1" || die "unknown service or profile '$1' (services: ${all_services[*]} ${extra_services[*]}; profiles: train fly-expert fly-snn)"
       services+=("$1"); shift ;;
  esac
done
case "$profile" in
  train)
    services=(physics camera expert snn_inference snn_learner)
    export SPIKESERVO_ARGS_PHYSICS="--set lockstep.await_features=true ${SPIKESERVO_ARGS_PHYSICS:-}" ;;
  fly-expert) services=(physics camera expert) ;;
  fly-snn)
    [ -n "$weights" ] || die "fly-snn needs --weights FILE (e.g. run/train/checkpoints/latest.safetensors)"
    [ -f "$weights" ] || die "no weights file $weights"
    services=(physics camera expert snn_inference)
    export SPIKESERVO_ARGS_SNN_INFERENCE="--weights $(cd "$(dirname "$weights")" && pwd)/$(basename "$weights") ${SPIKESERVO_ARGS_SNN_INFERENCE:-}" ;;
  "") [ -z "$weights" ] || die "--weights goes with the fly-snn profile" ;;
esac
[ ${#services[@]} -gt 0 ] || services=(physics expert camera)
# A discovery server placed on a namespace host is part of the set, and starts first.
if [ -n "${SPIKESERVO_PLACE_DISCOVERY:-}" ] && [ -z "${SPIKESERVO_UP_WORKER:-}" ] && [[ " ${services[*]} " != *" discovery "* ]]; then
  services=(discovery "${services[@]}")
fi
[[ "$workers" =~ ^[1-8]$ ]] || die "--workers takes a count from 1 to 8, not '$workers'"
# Inside a worker (the recursion below): its placement wins over any per-service line of a hosts
# file, which was sourced again while parsing the options.
if [ -n "${SPIKESERVO_UP_WORKER_PLACE:-}" ]; then
  for svc in "${services[@]}" cli; do
    export "SPIKESERVO_PLACE_$(echo "$svc" | tr '[:lower:]' '[:upper:]')=$SPIKESERVO_UP_WORKER_PLACE"
  done
fi
if [ "$workers" -gt 1 ]; then
  [ -z "${SPIKESERVO_NAMESPACE:-}" ] || die "--workers names the namespaces itself (w1..w$workers); unset SPIKESERVO_NAMESPACE"
  case "$profile" in
    fly-expert|fly-snn) die "--workers goes with the train profile or a list of services, not $profile (it selects a source in one set)" ;;
  esac
  # The learner drives the N workers.
  export SPIKESERVO_ARGS_SNN_LEARNER="--workers $workers ${SPIKESERVO_ARGS_SNN_LEARNER:-}"
  # Each worker is this script again in its namespace and run directory, with its placement; the
  # discovery server (first), the learner and the viewer (last) run once, here.
  # The viewer runs once too: it shows every namespace whose physics reports NodeStatus.
  worker_services=() learner=()
  for svc in "${services[@]}"; do
    case "$svc" in
      discovery) ;;
      snn_learner|viewer) learner+=("$svc") ;;
      *) worker_services+=("$svc") ;;
    esac
  done
  [ ${#worker_services[@]} -gt 0 ] || [ ${#learner[@]} -gt 0 ] ||
    die "--workers $workers needs a service to start (physics, camera, expert, snn_inference, snn_learner, viewer)"
  mkdir -p "$run_dir"
  if [[ " ${services[*]} " == *" discovery "* ]]; then
    bash "$0" --run-dir "$run_dir" --timeout "$timeout" ${hosts_file:+--hosts "$hosts_file"} discovery
  fi
  for i in $(seq 1 "$workers"); do
    [ ${#worker_services[@]} -gt 0 ] || break  # only the learner or the viewer, joining running workers
    place_var="SPIKESERVO_PLACE_W$i"
    say "worker w$i"
    SPIKESERVO_UP_WORKER_PLACE=${!place_var:-} SPIKESERVO_NAMESPACE="w$i" SPIKESERVO_UP_WORKER=1 \
      bash "$0" --run-dir "$run_dir/w$i" --timeout "$timeout" ${hosts_file:+--hosts "$hosts_file"} "${worker_services[@]}"
  done
  [ ${#learner[@]} -eq 0 ] && exit 0
  services=("${learner[@]}")
fi
export SPIKESERVO_RUN_DIR=$run_dir
mkdir -p "$run_dir"
# Placement belongs to a run directory: a set started with --hosts keeps its file there (read by
# status.sh and swap.sh); services added later to a running set join it; a new set started
# without --hosts must not inherit a stale one.
if [ -n "$hosts_file" ]; then
  [ "$(realpath "$hosts_file")" = "$(realpath -m "$run_dir/hosts.env")" ] || cp "$hosts_file" "$run_dir/hosts.env"
elif [ -f "$run_dir/hosts.env" ]; then
  if any_live_service; then load_hosts; else rm -f "$run_dir/hosts.env"; fi
fi
check_profile_environment "${hosts_file:-the environment}"
if [ "${SPIKESERVO_DDS_PROFILE:-}" = spikeservo_secure_peers ] && [[ " ${services[*]} " == *" discovery "* ]]; then
  die "profile spikeservo_secure_peers has no discovery server: its participants find each other through SPIKESERVO_PEERS"
fi
# The keystore belongs to the set as well (status.sh, swap.sh, an operator sourcing hosts.env).
if [ -n "$hosts_file" ] && secure_profile && ! grep -q '^SPIKESERVO_SECURITY_DIR=' "$run_dir/hosts.env"; then
  printf 'SPIKESERVO_SECURITY_DIR=%q\n' "$SPIKESERVO_SECURITY_DIR" >> "$run_dir/hosts.env"
fi
domain_id > "$run_dir/domain"

# The discovery server's command line: it listens where the clients are told to look.
discovery_command() {
  local addr=${SPIKESERVO_DISCOVERY_SERVER:-}
  [[ "$addr" =~ ^([0-9.]+):([0-9]+)$ ]] || die "the discovery service needs SPIKESERVO_DISCOVERY_SERVER=ip:port, not '$addr'"
  command -v fast-discovery-server >/dev/null || die "fast-discovery-server not found (fastdds-tools; deploy/setup.sh)"
  cmd=(fast-discovery-server -i 0 -l "${BASH_REMATCH[1]}" -p "${BASH_REMATCH[2]}")
  # The spikeservo services stop by themselves when SPIKESERVO_EXIT_WITH_PID's process is gone
  # (tests); the server cannot, so a watcher stops it (and forwards down.sh's SIGTERM).
  if [ -n "${SPIKESERVO_EXIT_WITH_PID:-}" ]; then
    cmd=(bash -c '"$@" & server=$!
      trap "kill \$server 2>/dev/null; wait \$server; exit 0" TERM INT
      while kill -0 "$SPIKESERVO_EXIT_WITH_PID" 2>/dev/null && kill -0 $server 2>/dev/null; do sleep 0.2; done
      kill $server 2>/dev/null; wait $server' discovery-watch "${cmd[@]}")
  fi
}

reported=()
trap '[ $? -eq 0 ] || echo "up.sh: services started so far keep running; stop them with deploy/down.sh" >&2' EXIT
for svc in "${services[@]}"; do
  if [ "$svc" = discovery ]; then
    discovery_command
  else
    cmd=("$build_dir/bin/spikeservo_$svc")
    [ -x "${cmd[0]}" ] || die "${cmd[0]} is not built (run deploy/build.sh)"
    reported+=("$svc")  # the discovery server has no NodeStatus to wait for
  fi
  if pid=$(live_pid "$svc"); then
    say "$svc already running (pid $pid)"
    continue
  fi
  var="SPIKESERVO_ARGS_$(echo "$svc" | tr '[:lower:]' '[:upper:]')"
  read -r -a extra <<< "${!var:-}"
  place "$svc"
  # setsid: a service outlives the shell that started it and ignores its Ctrl-C. `ip netns exec`
  # execs the service, so the pid recorded is the service's own.
  setsid "${host_prefix[@]}" "${cmd[@]}" "${extra[@]}" >"$run_dir/$svc.log" 2>&1 </dev/null &
  echo $! > "$run_dir/$svc.pid"
  say "started $svc (pid $!, log $run_dir/$svc.log${host_prefix[*]:+, netns ${host_prefix[3]}})"
done

# Nodes report "<namespace>/<service>" inside a worker's namespace.
qualified=()
for svc in "${reported[@]}"; do qualified+=("${SPIKESERVO_NAMESPACE:+$SPIKESERVO_NAMESPACE/}$svc"); done
wanted=$(IFS=,; echo "${qualified[*]}")
# The readiness check authenticates too. A host that is not the operator's has no certificate for
# `cli` (docs/deployment.md); it checks under the identity of a service it runs: status only reads.
ready_check() {
  if secure_profile && [ -z "${SPIKESERVO_SECURITY_IDENTITY:-}" ] && [ ! -f "$SPIKESERVO_SECURITY_DIR/cli.cert.pem" ]; then
    SPIKESERVO_SECURITY_IDENTITY=${reported[0]} cli "$@"
  else
    cli "$@"
  fi
}
# In attempts of at most 15 s, each a new CLI participant: one that starts while the survivors of
# a SIGKILLed service still send to its dead ports (for the 5 s lease) can miss them for good.
connected=1
if [ -n "$wanted" ]; then
  ready_deadline=$(( $(date +%s) + timeout ))
  connected=0
  while [ $connected -eq 0 ]; do
    left=$(( ready_deadline - $(date +%s) ))
    [ "$left" -gt 0 ] || break
    attempt=$(( left < 15 ? left : 15 ))
    # The last attempt's complaint (what is not connected) is shown if none succeeds.
    if ready_check status --wait "$wanted" --timeout "$attempt" --quiet --log-level error 2>"$run_dir/.ready.err"; then
      connected=1
    fi
  done
  [ $connected -eq 1 ] || cat "$run_dir/.ready.err" >&2
  rm -f "$run_dir/.ready.err"
fi
# Connected or not, the set's shared memory is recorded for down.sh (docs/architecture.md).
for svc in "${services[@]}"; do record_shm "$svc"; done
if [ $connected -eq 0 ]; then
  for svc in "${services[@]}"; do
    echo "--- $run_dir/$svc.log (last lines)" >&2
    tail -n 20 "$run_dir/$svc.log" >&2 || true
  done
  die "services did not connect within ${timeout} s (stop them with deploy/down.sh)"
fi
case "$profile" in
  fly-expert) cli select expert --log-level error >/dev/null ;;
  fly-snn) cli select snn --log-level error >/dev/null ;;
esac
say "up: ${services[*]} on DDS domain $(domain_id), run dir $run_dir${profile:+ (profile $profile)}"
