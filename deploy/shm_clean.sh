#!/usr/bin/env bash
# Removes Fast DDS files in /dev/shm that no process has mapped any more: what a SIGKILLed
# participant leaves behind (segments, port segments, their lock files and semaphores).
# `fastdds shm clean` misses port segments and semaphores of killed processes (measured on
# Fast DDS 2.9.1). Files younger than 2 s are kept: a process may be between creating and
# mapping one. Safe on a shared machine: a file nobody maps is nobody's.
#
#   deploy/shm_clean.sh [--dry-run]
set -euo pipefail
dry_run=0
[ "${1:-}" = "--dry-run" ] && dry_run=1
declare -A mapped=()
while read -r path; do mapped[${path#/dev/shm/}]=1; done < <(cat /proc/[0-9]*/maps 2>/dev/null | grep -o '/dev/shm/[^ ]*' | sort -u)
now=$(date +%s)
removed=0
shopt -s nullglob
for f in /dev/shm/fastrtps_* /dev/shm/sem.fastrtps_* /dev/shm/fast_datasharing_*; do
  name=${f#/dev/shm/}
  base=${name%_el}; base=${base%_sl}                    # lock files follow their segment
  [ -n "${mapped[$name]:-}" ] || [ -n "${mapped[$base]:-}" ] && continue
  [ $(( now - $(stat -c %Y "$f") )) -ge 2 ] || continue
  if [ $dry_run -eq 1 ]; then echo "would remove $f"; else rm -f "$f"; fi
  removed=$((removed + 1))
done
[ $removed -eq 0 ] || echo "shm_clean: removed $removed orphaned Fast DDS file(s) from /dev/shm"
