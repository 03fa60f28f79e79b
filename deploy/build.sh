#!/usr/bin/env bash
# Configures and builds spikeservo into build/ (or $SPIKESERVO_BUILD_DIR). Incremental.
set -euo pipefail
source "$(dirname "$0")/lib.sh"
generator=()
command -v ninja >/dev/null && [ ! -f "$build_dir/Makefile" ] && generator=(-G Ninja)
cmake -S "$root" -B "$build_dir" "${generator[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DSPIKESERVO_WERROR="${SPIKESERVO_WERROR:-ON}" >/dev/null
cmake --build "$build_dir" -j "$(nproc)"
