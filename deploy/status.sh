#!/usr/bin/env bash
# Shows which services of a run directory are alive, then what they report over DDS.
#
#   deploy/status.sh [--run-dir D]
set -euo pipefail
source "$(dirname "$0")/lib.sh"
[ "${1:-}" = "--run-dir" ] && run_dir=$2
[ -f "$run_dir/domain" ] && export SPIKESERVO_DOMAIN=$(cat "$run_dir/domain")
load_hosts
any=0
for f in "$run_dir"/*.pid; do
  [ -e "$f" ] || continue
  any=1
  svc=$(basename "$f" .pid)
  if pid=$(live_pid "$svc"); then echo "$svc: running (pid $pid)"; else echo "$svc: not running (stale pid file)"; fi
done
[ $any -eq 1 ] || echo "no services started from $run_dir"
# A secure participant authenticates with each service before it hears from it: 1-3 s on this
# 2-core machine under load, where the default 1 s of listening showed only some of them.
listen=()
if secure_profile; then listen=(--set status_listen_s=4); fi
cli status --log-level error "${listen[@]}" || true
