#!/usr/bin/env bash
# Removes Fast DDS files in /dev/shm that no process has mapped any more: what a SIGKILLed
# participant leaves behind (segments, port segments, their lock files and semaphores).
# `fastdds shm clean` misses port segments and semaphores of killed processes (measured on
# Fast DDS 2.9.1). A file must be unmapped in two scans 0.2 s apart: a live process maps a file
# within microseconds of creating it. Safe on a shared machine: a file nobody maps is nobody's.
#
#   deploy/shm_clean.sh [--dry-run]
set -euo pipefail
dry_run=0
[ "${1:-}" = "--dry-run" ] && dry_run=1
shopt -s nullglob

mapped_now() { cat /proc/[0-9]*/maps 2>/dev/null | grep -o '/dev/shm/[^ ]*' | sed 's|^/dev/shm/||' | sort -u; }
candidates() {
  local f
  for f in /dev/shm/fastrtps_* /dev/shm/sem.fastrtps_* /dev/shm/fast_datasharing_*; do echo "${f#/dev/shm/}"; done
}
# Unmapped files; a lock file (_el, _sl) belongs to its segment and goes with it.
orphans() {
  declare -A mapped=()
  local m name base
  while read -r m; do [ -n "$m" ] && mapped[$m]=1; done < <(mapped_now)
  while read -r name; do
    base=${name%_el}; base=${base%_sl}
    [ -n "${mapped[$name]:-}" ] || [ -n "${mapped[$base]:-}" ] || echo "$name"
  done < <(candidates)
}

first=$(orphans | sort)
[ -n "$first" ] || exit 0
sleep 0.2
second=$(orphans | sort)
removed=0
while read -r name; do
  [ -n "$name" ] || continue
  if [ $dry_run -eq 1 ]; then echo "would remove /dev/shm/$name"; else rm -f "/dev/shm/$name"; fi
  removed=$((removed + 1))
done < <(comm -12 <(echo "$first") <(echo "$second"))
[ $removed -eq 0 ] || echo "shm_clean: removed $removed orphaned Fast DDS file(s) from /dev/shm"
