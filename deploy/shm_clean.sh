#!/usr/bin/env bash
# Removes Fast DDS files in /dev/shm that a service set left behind: what a SIGKILLed participant
# leaves (segments, port segments, their lock files and semaphores). `fastdds shm clean` misses
# port segments and semaphores of killed processes (measured on Fast DDS 2.9.1).
#
#   deploy/shm_clean.sh [--dry-run] --domain D [--owned LIST ...]   what down.sh runs
#   deploy/shm_clean.sh [--dry-run] --all-orphans                   every orphan on the machine
#
# A file goes only if both hold:
#   - its owner is gone: no process maps it or holds it (or its lock file) open, in two scans
#     0.2 s apart (a live participant maps a file within microseconds of creating it, and holds
#     its lock file <name>_el or _sl open for as long as it lives);
#   - it is this set's: a port of domain D (ports 7400 + 250 D ... + 249, RTPS's port formula), or
#     a segment named in one of the LIST files (up.sh and down.sh record there what the set's
#     services mapped; a segment's name does not say its domain).
# --all-orphans drops the second condition: files of other users' sets on other domains go too.
set -euo pipefail
dry_run=0
domain=
all=0
lists=()
while [ $# -gt 0 ]; do
  case "$1" in
    --dry-run) dry_run=1; shift ;;
    --domain) domain=${2:-}; shift 2 ;;
    --owned) lists+=("${2:-}"); shift 2 ;;
    --all-orphans) all=1; shift ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    *) echo "shm_clean.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
if [ $all -eq 0 ]; then
  [[ "$domain" =~ ^[0-9]+$ ]] && [ "$domain" -le 232 ] ||
    { echo "shm_clean.sh: --domain needs a DDS domain id in [0, 232], not '$domain' (or --all-orphans)" >&2; exit 2; }
fi
shopt -s nullglob

# Recorded segments of this set.
declare -A owned=()
for list in "${lists[@]}"; do
  [ -f "$list" ] || continue
  while read -r name; do [ -n "$name" ] && owned[$name]=1; done < "$list"
done

# The file's base name: a lock file (_el, _sl) and a port's semaphore go with their segment.
base_of() {
  local b=${1#sem.}
  b=${b%_mutex}; b=${b%_el}; b=${b%_sl}
  echo "$b"
}
ours() {
  [ $all -eq 1 ] && return 0
  local b port
  b=$(base_of "$1")
  [ -n "${owned[$b]:-}" ] && return 0
  [[ "$b" =~ ^fastrtps_port([0-9]+)$ ]] || return 1
  port=${BASH_REMATCH[1]}
  [ "$port" -ge $((7400 + 250 * domain)) ] && [ "$port" -le $((7649 + 250 * domain)) ]
}

held_now() {
  {
    cat /proc/[0-9]*/maps 2>/dev/null | grep -o '/dev/shm/[^ ]*' || true
    find /proc/[0-9]*/fd -lname '/dev/shm/*' -printf '%l\n' 2>/dev/null || true
  } | sed 's|^/dev/shm/||' | sort -u
}
candidates() {
  local f
  for f in /dev/shm/fastrtps_* /dev/shm/sem.fastrtps_* /dev/shm/fast_datasharing_*; do echo "${f#/dev/shm/}"; done
}
# This set's files whose segment nobody holds.
orphans() {
  declare -A held=()
  local h name
  while read -r h; do [ -n "$h" ] && held[$(base_of "$h")]=1; done < <(held_now)
  while read -r name; do
    [ -n "${held[$(base_of "$name")]:-}" ] || ! ours "$name" || echo "$name"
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
