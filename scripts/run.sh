#!/usr/bin/env bash
# Quick start 1: set up, build, and run the main job on the embedded default
# scenario (the paper's setup): the tuner. Extra arguments go to `tuner`.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$here/scripts/setup.sh" "$here/build"
"$here/build/bin/tuner" "$@"
