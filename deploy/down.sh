#!/usr/bin/env bash
# Stops services started by up.sh: SIGTERM, then SIGKILL after a timeout, then removes the
# set's Fast DDS shared-memory files that no live process holds any more (deploy/shm_clean.sh).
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
all=0
if [ ${#services[@]} -eq 0 ]; then
  all=1
  for f in "$run_dir"/*.pid; do [ -e "$f" ] && services+=("$(basename "$f" .pid)"); done
fi

pids=()
for svc in "${services[@]}"; do
  record_shm "$svc"  # what it maps now, in case a SIGKILL below leaves it behind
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

# A killed process leaves its shared memory behind: remove what this set's services recorded and
# this domain's ports, once no live process holds them. Other sets' files stay.
lists=()
for f in "$run_dir"/*.shm; do [ -e "$f" ] && lists+=(--owned "$f"); done
domain=$(cat "$run_dir/domain" 2>/dev/null || domain_id)
bash "$(dirname "$0")/shm_clean.sh" --domain "$domain" "${lists[@]}" || true
# A list is done with once its service is down and every file it names is gone.
for f in "$run_dir"/*.shm; do
  [ -e "$f" ] || continue
  svc=$(basename "$f" .shm)
  live_pid "$svc" >/dev/null && continue
  left=$(while read -r n; do if [ -e "/dev/shm/$n" ]; then echo "$n"; fi; done < "$f")
  if [ -n "$left" ]; then echo "$left" > "$f"; else rm -f "$f"; fi
done
# Worker sets (up.sh --workers) live in run-dir/w<i>: stopped after this directory's own services
# (the learner), so that the learner stops cleanly rather than seeing its workers vanish.
if [ $all -eq 1 ]; then
  for d in "$run_dir"/w[0-9]*/; do
    if [ -f "$d/domain" ]; then bash "$0" --run-dir "${d%/}" --timeout "$timeout"; fi
  done
fi
