#!/usr/bin/env bash
# The main job, end to end on a fresh Debian 12 machine: install, build, start the services
# (physics, expert, camera), fly one expert episode over DDS, save the camera's view, print the
# summary, stop the services.
#
#   deploy/run.sh [--seed S] [--steps N] [--run-dir D]
set -euo pipefail
here=$(dirname "$0")
seed=1
steps=600
while [ $# -gt 0 ]; do
  case "$1" in
    --seed) seed=$2; shift 2 ;;
    --steps) steps=$2; shift 2 ;;
    --run-dir) export SPIKESERVO_RUN_DIR=$2; shift 2 ;;
    -h|--help) sed -n '2,6p' "$0"; exit 0 ;;
    *) echo "run.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
source "$here/lib.sh"

say "1/4 setup (installs missing Debian packages)"
bash "$here/setup.sh"
say "2/4 build"
bash "$here/build.sh"
say "3/4 start services"
trap 'bash "$here/down.sh" >/dev/null' EXIT
bash "$here/up.sh" physics expert camera
say "4/4 episode: seed $seed, $steps steps, expert driving"
summary=$("$build_dir/bin/spikeservo" episode --seed "$seed" --steps "$steps" --source expert --log-level warn)
echo "$summary"
mkdir -p "$run_dir"
"$build_dir/bin/spikeservo" snapshot --out "$run_dir/snapshot.png" --log-level warn >/dev/null &&
  say "camera view saved to $run_dir/snapshot.png"
python3 - "$summary" <<'PY'
import json, sys
s = json.loads(sys.argv[1])
print(f"\nepisode {s['episode']}: {s['status']} after {s['steps']} steps")
print(f"  final position  [{s['final_pos_m'][0]:.3f}, {s['final_pos_m'][1]:.3f}, {s['final_pos_m'][2]:.3f}] m")
print(f"  final error     {100 * s['final_error_m']:.1f} cm from the target")
print(f"  deadlines missed {s['missed_deadlines']}, commands rejected {s['rejected_commands']}")
print(f"  {s['steps_per_s']:.0f} control steps/s over DDS ({s['steps_per_s'] * 0.04:.0f}x real time)")
PY
