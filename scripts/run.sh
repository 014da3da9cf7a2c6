#!/usr/bin/env bash
# Quick start 1: set up, build, and run the main job on the embedded default
# scenario (the paper's setup): `reproduce` runs simulate, verifier and the
# tuner's paper study and writes results/reproduce/report.md (and .html).
# Extra arguments go to `reproduce` (e.g. --quick, --out DIR).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$here/scripts/setup.sh" "$here/build"
"$here/build/bin/reproduce" "$@"
