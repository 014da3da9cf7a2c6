#!/usr/bin/env bash
# Regenerate the README gallery (docs/gallery/*.png) from a full `reproduce` run.
# Usage: scripts/gallery.sh   (builds first if needed; takes about half a minute)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
[ -x "$here/build/bin/reproduce" ] || bash "$here/scripts/setup.sh" "$here/build"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$here/build/bin/reproduce" --out "$tmp/r"
mkdir -p "$here/docs/gallery"
cp "$tmp/r/figures/fig2_link1.png" "$tmp/r/figures/fig8_torques.png" "$tmp/r/figures/V_paper.png" \
   "$tmp/r/figures/V_smoothed_vs_paper.png" "$here/docs/gallery/"
cp "$tmp/r/tuning/pareto.png" "$tmp/r/tuning/tradeoff_gamma.png" "$here/docs/gallery/"
echo "gallery: updated $here/docs/gallery"
