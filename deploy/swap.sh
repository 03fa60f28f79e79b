#!/usr/bin/env bash
# Hands the vehicle to another command source at the next control step.
#
#   deploy/swap.sh snn|expert|external [--run-dir D]
set -euo pipefail
source "$(dirname "$0")/lib.sh"
[ $# -ge 1 ] || die "usage: deploy/swap.sh snn|expert|external [--run-dir D]"
source_name=$1; shift
[ "${1:-}" = "--run-dir" ] && run_dir=$2
[ -f "$run_dir/domain" ] && export SPIKESERVO_DOMAIN=$(cat "$run_dir/domain")
load_hosts
cli select "$source_name" --log-level error
