#!/usr/bin/env bash
# Scaling of a simulation's time with the simulated time (issue 9 "speed"):
# fits time = intercept + slope * cycles by least squares over the
# BM_Scaling*/cycles:N runs of bench_simulate (1, 2, 4, 8 paper cycles of
# 4.1667 s) and prints, per integrator, the slope (ms per cycle), the
# intercept (ms of fixed cost per run) and R^2.
#
#   scripts/bench_scaling.sh                      # runs build/bin/bench_simulate
#   scripts/bench_scaling.sh results.json         # reads a --benchmark_format=json
#                                                 # (or --benchmark_out) file
#   scripts/bench_scaling.sh --benchmark_min_time=0.1   # other arguments go to
#                                                 # bench_simulate (a quick check)
#
# The time of a point is the median aggregate of its repetitions when the JSON
# has one, else the mean aggregate, else the mean of its iteration runs. SCALING_TIME=cpu_time fits the
# CPU time instead of the wall time (real_time); BUILD_DIR (default build)
# names the build folder. Needs only bash, sed and awk.
# Exit status: 0 done, 1 the JSON lacks the runs (fewer than 2 cycle counts of
# an integrator, a run with an error) or the benchmark program failed.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
field="${SCALING_TIME:-real_time}"
case "$field" in real_time | cpu_time) ;; *) echo "bench_scaling.sh: SCALING_TIME=$field: use real_time or cpu_time" >&2; exit 1 ;; esac

if [[ $# -ge 1 && -f "$1" ]]; then
  [[ $# -eq 1 ]] || { echo "bench_scaling.sh: a JSON file takes no further arguments" >&2; exit 1; }
  json="$(cat "$1")"
  source_name="$1"
else
  bin="${BUILD_DIR:-$here/build}/bin/bench_simulate"
  [[ -x "$bin" ]] || { echo "bench_scaling.sh: $bin not found (build it: cmake --build build --target bench_simulate)" >&2; exit 1; }
  json="$("$bin" --benchmark_filter='^BM_Scaling' --benchmark_format=json "$@")" ||
    { echo "bench_scaling.sh: $bin failed" >&2; exit 1; }
  source_name="$bin"
fi

# One JSON token per line ({, }, "key": value), then one record per object.
printf '%s\n' "$json" | sed -e 's/[{}]/\n&\n/g' -e 's/,/\n/g' | awk -v field="$field" -v src="$source_name" '
  function unq(s) { gsub(/^[ \t]+|[ \t\r]+$/, "", s); gsub(/^"|"$/, "", s); return s }
  function ms(v, unit) { return unit == "ns" ? v / 1e6 : unit == "us" ? v / 1e3 : unit == "s" ? v * 1e3 : v }
  /^[ \t]*\{[ \t]*$/ { delete rec; next }
  /^[ \t]*\}[ \t]*$/ {
    if (!("name" in rec) || rec["name"] !~ /^BM_Scaling[A-Za-z0-9_]*\/cycles:[0-9]+/) next
    fam = rec["name"]; sub(/\/cycles:.*/, "", fam)
    c = rec["name"]; sub(/^[^\/]*\/cycles:/, "", c); sub(/[^0-9].*/, "", c)
    if (rec["error_occurred"] == "true") { errors[fam "/cycles:" c] = rec["error_message"]; next }
    if (!(field in rec)) next
    key = fam SUBSEP c
    fams[fam] = 1
    v = ms(rec[field] + 0, rec["time_unit"])
    if (rec["run_type"] == "aggregate") {
      if (rec["aggregate_name"] == "median") { median[key] = v; have[key] = 1 }
      if (rec["aggregate_name"] == "mean") { amean[key] = v; have[key] = 1 }
    } else { sum[key] += v; n[key]++; have[key] = 1 }
    next
  }
  {
    i = index($0, ":"); if (i == 0) next
    k = unq(substr($0, 1, i - 1)); v = unq(substr($0, i + 1))
    rec[k] = v
  }
  END {
    bad = 0
    for (e in errors) { printf "bench_scaling.sh: %s failed: %s\n", e, errors[e] > "/dev/stderr"; bad = 1 }
    split("BM_ScalingFastNoTrace BM_ScalingAccurate BM_ScalingFastTrace", expected, " ")
    for (i = 1; i in expected; i++)
      if (!(expected[i] in fams)) { printf "bench_scaling.sh: %s: no %s runs in the JSON\n", src, expected[i] > "/dev/stderr"; bad = 1 }
    for (i = 1; i in expected; i++) if (!(expected[i] in fams)) exit 1
    nmed = nmean = 0
    for (key in have) if (key in median) nmed++; else nmean++
    how = nmean == 0 ? "median of the repetitions" : nmed == 0 ? "mean of the repetitions or runs" : "median of the repetitions where given, else mean"
    printf "time = intercept + slope * cycles (least squares; %s, %s; one cycle = 4.1667 s simulated)\n", field, how
    for (i = 1; i in expected; i++) {
      f = expected[i]; np = 0; sx = sy = sxx = sxy = 0
      delete xs; delete ys
      for (key in have) {
        split(key, p, SUBSEP); if (p[1] != f) continue
        y = (key in median) ? median[key] : (key in amean) ? amean[key] : sum[key] / n[key]
        np++; xs[np] = p[2] + 0; ys[np] = y
        sx += xs[np]; sy += y; sxx += xs[np] * xs[np]; sxy += xs[np] * y
      }
      den = np * sxx - sx * sx
      if (np < 2 || den == 0) { printf "bench_scaling.sh: %s: %d distinct cycle counts in the JSON, need at least 2\n", f, np > "/dev/stderr"; bad = 1; continue }
      slope = (np * sxy - sx * sy) / den; icpt = (sy - slope * sx) / np
      ssr = sst = 0
      for (j = 1; j <= np; j++) { r = ys[j] - (icpt + slope * xs[j]); ssr += r * r; sst += (ys[j] - sy / np) ^ 2 }
      r2 = sst > 0 ? 1 - ssr / sst : 1
      name = f; sub(/^BM_Scaling/, "", name)
      printf "\n%s (%s): slope %.4g ms/cycle, intercept %.4g ms/run, R^2 %.6f\n", name, f, slope, icpt, r2
      # the points, by cycles
      for (a = 1; a <= np; a++) for (b = a + 1; b <= np; b++) if (xs[b] < xs[a]) { t = xs[a]; xs[a] = xs[b]; xs[b] = t; t = ys[a]; ys[a] = ys[b]; ys[b] = t }
      for (j = 1; j <= np; j++)
        printf "  cycles %2d: %10.4f ms  (fit %10.4f, residual %+8.4f; %.4g ms/cycle)\n", xs[j], ys[j], icpt + slope * xs[j], ys[j] - icpt - slope * xs[j], ys[j] / xs[j]
    }
    exit bad
  }'
