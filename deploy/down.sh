#!/usr/bin/env bash
# Stops services started by up.sh: SIGTERM, then SIGKILL after a timeout, then removes
# Fast DDS shared-memory segments that no live process holds any more.
#
#   deploy/down.sh [--run-dir D] [--timeout S] [service ...]   (default: every service in the run dir)
set -euo pipefail
source "$(dirname "$0")/lib.sh"

timeout=5
services=()
while [ $# -gt 0 ]; do
  case "$1" in
    --run-dir) run_dir=$2; shift 2 ;;
    --timeout) timeout=$2; shift 2 ;;
    -h|--help) sed -n '2,6p' "$0"; exit 0 ;;
    -*) die "unknown option $1" ;;
    *) services+=("$1"); shift ;;
  esac
done
if [ ${#services[@]} -eq 0 ]; then
  for f in "$run_dir"/*.pid; do [ -e "$f" ] && services+=("$(basename "$f" .pid)"); done
fi

pids=()
for svc in "${services[@]}"; do
  if pid=$(live_pid "$svc"); then
    kill -TERM "$pid" 2>/dev/null || true
    pids+=("$svc:$pid")
  fi
done

deadline=$(( $(date +%s%N) + timeout * 1000000000 ))
for entry in "${pids[@]}"; do
  svc=${entry%%:*}; pid=${entry##*:}
  while kill -0 "$pid" 2>/dev/null && [ "$(date +%s%N)" -lt "$deadline" ]; do sleep 0.05; done
  if kill -0 "$pid" 2>/dev/null; then
    say "$svc (pid $pid) ignored SIGTERM for ${timeout} s: SIGKILL"
    kill -KILL "$pid" 2>/dev/null || true
  else
    say "stopped $svc (pid $pid)"
  fi
done
for svc in "${services[@]}"; do rm -f "$run_dir/$svc.pid"; done
# The placement went with the last service of the set.
any_live_service || rm -f "$run_dir/hosts.env"

# A killed process leaves its shared memory behind; remove what no live process holds.
bash "$(dirname "$0")/shm_clean.sh" || true
