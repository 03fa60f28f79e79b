#!/usr/bin/env bash
# Where the CPU goes when the live viewer watches a lockstep: starts physics, expert and camera
# (and the viewer with Foxglove's client tests/viewer_client/subscribe_all.mjs, unless --no-viewer)
# on a private DDS domain, flies 2000-step expert episodes with `spikeservo episode` (3, or
# --episodes N), and prints each episode's steps/s and each process's CPU time over them
# (/proc utime + stime, in 10 ms ticks). One line per run; compare lines of one session only.
#
#   tests/bench/viewer_cpu.sh [--no-viewer] [--episodes N] [--only TOPIC,TOPIC...] [--set key=value ...]
#
# --only subscribes the client to those channels (e.g. /spikeservo/state); --set goes to the
# viewer (e.g. --set throttle_at_source=false). SPIKESERVO_DDS_PROFILE and SPIKESERVO_DDS_PROFILES
# choose the profile and the profiles file, as for any service. Not a test.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
source "$here/../../deploy/lib.sh"
viewer=1 only= sets=() episodes=3
while [ $# -gt 0 ]; do
  case "$1" in
    --no-viewer) viewer=0; shift ;;
    --only) only=$2; shift 2 ;;
    --episodes) episodes=$2; shift 2 ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    *) die "unknown option $1 (see --help)" ;;
  esac
done
case $episodes in ''|*[!0-9]*|0) die "--episodes takes a count of 1 or more, not '$episodes'" ;; esac
build=${SPIKESERVO_BUILD_DIR:-$root/build}
work=$(mktemp -d)
export SPIKESERVO_DOMAIN=${SPIKESERVO_DOMAIN:-$(( 100 + $$ % 100 ))} SPIKESERVO_RUN_DIR=$work/run
port=$(( 20000 + $$ % 20000 ))
client=
cleanup() {
  [ -n "$client" ] && kill "$client" 2>/dev/null
  "$root/deploy/down.sh" >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT
services=(physics expert camera)
if [ $viewer -eq 1 ]; then
  services+=(viewer)
  export SPIKESERVO_ARGS_VIEWER="--set port=$port ${sets[*]}"
fi
"$root/deploy/up.sh" "${services[@]}" >/dev/null || die "the services did not start"
if [ $viewer -eq 1 ]; then
  node "$root/tests/viewer_client/subscribe_all.mjs" --url "ws://127.0.0.1:$port" --ready "$work/ready" \
    ${only:+--only "$only"} >"$work/client.out" &
  client=$!
  for _ in $(seq 100); do [ -f "$work/ready" ] && break; sleep 0.1; done
  [ -f "$work/ready" ] || die "the Foxglove client did not subscribe (is tests/viewer_client installed?)"
  sleep 1  # channels advertised after the first batch
fi
declare -A pid before
for s in "${services[@]}"; do pid[$s]=$(cat "$SPIKESERVO_RUN_DIR/$s.pid"); done
[ -n "$client" ] && pid[client]=$client
ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }
for k in "${!pid[@]}"; do before[$k]=$(ticks "${pid[$k]}"); done
rates=
for seed in $(seq "$episodes"); do
  out=$("$build/bin/spikeservo" episode --steps 2000 --seed "$seed" 2>/dev/null)
  rates+=" $(/usr/bin/python3 -c 'import json,sys; print(round(json.loads(sys.argv[1])["steps_per_s"]))' "$out")"
done
line="viewer=$viewer only=${only:-all} ${sets[*]} steps/s:$rates | CPU ticks:"
for k in $(printf '%s\n' "${!pid[@]}" | sort); do line+=" $k=$(( $(ticks "${pid[$k]}") - ${before[$k]} ))"; done
echo "$line"
