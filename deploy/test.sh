#!/usr/bin/env bash
# The test command: installs what is missing, builds, runs every test with a per-test timeout.
#
#   deploy/test.sh [ctest arguments...]      e.g. deploy/test.sh -R Lockstep
set -euo pipefail
here=$(dirname "$0")
bash "$here/setup.sh"
bash "$here/build.sh"
source "$here/lib.sh"
cd "$build_dir"
ctest --output-on-failure --timeout 300 -j "$(nproc)" "$@"
