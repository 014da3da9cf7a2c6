#!/usr/bin/env bash
# Byte-identity check for refactors: run a fixed set of configurations of the
# four programs from BIN_DIR into OUT_DIR and write OUT_DIR/manifest.txt, one
# line per output file (sha256, path) plus each run's exit code, stdout and
# stderr. Fields that measure the machine (wall times, evaluations per second)
# are masked before hashing, and so is BIN_DIR where an output names it;
# everything else must match byte for byte. The scenario files are named by
# their path in this checkout: compare runs made from the same checkout
# (--ref runs both builds with this checkout's data/).
#
#   scripts/golden.sh build/bin /tmp/golden-new
#   scripts/golden.sh --compare /tmp/golden-old /tmp/golden-new
#   scripts/golden.sh --ref <git-ref>   # build <git-ref> in a worktree, run both, compare
#   scripts/golden.sh --rehash OUT_DIR BIN_DIR   # re-hash an earlier run (after a change of the masking)
set -uo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

mask() {  # wall-clock fields and progress lines only
  python3 -c '
import re, sys
subs = [
    (r"(\"[a-z_]*(wall|elapsed|runtime|seconds|duration|per_s)[a-z_]*\"\s*:\s*)[-0-9.eE+]+", r"\1<t>"),
    (r"\| [0-9]+(\.[0-9]+)? s \|", "| <t> s |"),
    (r"<td>[0-9]+(\.[0-9]+)? s</td>", "<td><t> s</td>"),
    (r"(wall time|elapsed) [0-9]+(\.[0-9]+)? ?s", r"\1 <t> s"),
    (r", [0-9]+(\.[0-9]+)? s$", ", <t> s"),
    (r"\.new\.[A-Za-z0-9]{6}", ".new.<r>"),
    (r"[0-9]+(\.[0-9]+)? s wall", "<t> s wall"),
    (r"\([0-9]+(\.[0-9]+)? s\)", "(<t> s)"),
]
import os
bin_dir = os.environ.get("GOLDEN_BIN", "")
out = sys.stdout.buffer
for raw in sys.stdin.buffer:
    line = raw.decode("utf-8", "surrogateescape")
    if re.search(r"ETA [0-9]|evaluations \(total [0-9]", line):
        continue
    if bin_dir:
        line = line.replace(bin_dir, "<bin>")  # the paths of the programs (the reproduce report names them)
    for a, b in subs:
        line = re.sub(a, b, line)
    out.write(line.encode("utf-8", "surrogateescape"))
'
}

hash_runs() {  # BIN_DIR OUT_DIR: OUT_DIR/manifest.txt from OUT_DIR/runs
  local bin="$1" out="$2"
  export GOLDEN_BIN="$bin"
  ( cd "$out/runs" && find . -type f | LC_ALL=C sort | while read -r f; do
      case "$f" in
        *.png|*.svg) printf '%s  %s\n' "$(sha256sum <"$f" | cut -d' ' -f1)" "$f" ;;
        *) printf '%s  %s\n' "$(mask <"$f" | sha256sum | cut -d' ' -f1)" "$f" ;;
      esac
    done ) >"$out/manifest.txt"
}

run_all() {
  local bin="$1" out="$2"
  rm -rf "$out"; mkdir -p "$out/runs"
  local sc="$here/data/scenarios" rb="$here/data/robust"
  local n=0
  run() {  # run NAME program args...
    local name="$1"; shift
    local prog="$1"; shift
    ( cd "$out/runs" && "$bin/$prog" "$@" >"$name.stdout" 2>"$name.stderr"; echo $? >"$name.rc" )
    n=$((n + 1))
  }
  run sim_default      simulate --quiet --out sim_default
  run sim_encoder      simulate "$sc/paper-encoder.yaml" --out sim_encoder
  run sim_smoothed     simulate "$sc/paper-smoothed.yaml" --set controller.gamma=20 --out sim_smoothed
  run sim_badset       simulate --set controller.gamma=-1 --out sim_badset
  run sim_badfile      simulate /nonexistent.yaml --out sim_badfile
  run ver_default      verifier --trajectories 6 --threads 1 --out ver_default
  run ver_threads      verifier --trajectories 6 --threads 2 --out ver_threads --brief
  run ver_encoder      verifier --scenario "$sc/paper-encoder.yaml" --trajectories 4 --out ver_encoder
  run ver_falsify      verifier --trajectories 2 --falsify 24 --mismatch 0.1 --out ver_falsify
  run ver_eps          verifier --set controller.epsilon=0.05 --set controller.mb=20 --trajectories 4 --out ver_eps
  run ver_bad          verifier --trajectories -3 --out ver_bad
  run tun_quick        tuner --quick --threads 2 --out tun_quick
  run tun_quick_noplot tuner --quick --threads 1 --no-plots --out tun_quick_noplot
  run tun_constr       tuner --quick --no-plots --objective constrained --max-track 0.02 --out tun_constr
  run tun_weighted     tuner --quick --no-plots --weights track=1,chatter=2 --tune gamma,epsilon,kd --bounds kd=10:60 --out tun_weighted
  run tun_fix          tuner --quick --no-plots --fix eta=0.5 --chatter-metric hf_power_share --out tun_fix
  run tun_robust       tuner --quick --no-plots --robust "$rb/paper-mass-and-start.yaml" --out tun_robust
  run tun_verified     tuner --quick --no-plots --require verified --max-evals 60 --out tun_verified
  run tun_moea         tuner --quick --no-plots --moea moead --max-evals 80 --out tun_moea
  run tun_resume       tuner --quick --no-plots --resume tun_quick_noplot --out tun_resume
  run tun_paper        tuner --paper-study --quick --no-plots --out tun_paper
  run tun_encoder      tuner "$sc/paper-encoder.yaml" --quick --no-plots --max-torque 150 --out tun_encoder
  run tun_bad          tuner --quick --bounds gamma=5:1 --out tun_bad
  run rep_quick        reproduce --quick --out rep_quick
  # Gains files written by the tuner feed the verifier (a file that travels).
  local gf; gf="$(cd "$out/runs" && ls tun_quick/*gains*.yaml 2>/dev/null | head -1)"
  if [ -n "$gf" ]; then run ver_gainsfile verifier --gains "$gf" --trajectories 2 --out ver_gainsfile; fi
  hash_runs "$bin" "$out"
  echo "golden: $n runs, $(wc -l <"$out/manifest.txt") files -> $out/manifest.txt"
}

compare() {
  local a="$1" b="$2"
  if diff <(cat "$a/manifest.txt") <(cat "$b/manifest.txt") >/dev/null; then
    echo "golden: identical ($(wc -l <"$a/manifest.txt") files)"; return 0
  fi
  echo "golden: DIFFERENT"; diff "$a/manifest.txt" "$b/manifest.txt" | head -40
  return 1
}

case "${1:-}" in
  --compare) compare "$2" "$3" ;;
  --rehash) hash_runs "$3" "$2" ;;  # --rehash OUT_DIR BIN_DIR: the manifest again (after a change of the masking)
  --ref)
    ref="$2"; wt="$(mktemp -d /tmp/golden-ref.XXXXXX)"
    git -C "$here" worktree add --detach "$wt/src" "$ref" >/dev/null || exit 1
    cmake -S "$wt/src" -B "$wt/build" -DCMAKE_BUILD_TYPE=Release -DSWITCHTUNE_BUILD_TESTS=OFF -DSWITCHTUNE_BUILD_BENCH=OFF >/dev/null &&
      cmake --build "$wt/build" -j"$(nproc)" >/dev/null || exit 1
    run_all "$wt/build/bin" "$wt/old"
    run_all "${3:-$here/build/bin}" "$wt/new"
    compare "$wt/old" "$wt/new"; rc=$?
    git -C "$here" worktree remove --force "$wt/src"
    exit $rc ;;
  *) run_all "$(cd "$1" && pwd)" "$2" ;;
esac
