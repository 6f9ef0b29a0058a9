#!/usr/bin/env bash
# Side by side, on this machine, one core: the project's C version of the closed loop
# (benches/c-anchor/loop.c) against twip's step, its lane engine and a Monte-Carlo sweep.
#
#   benches/c-anchor/run.sh [ANCHOR_DIR]
#
# loop.c is the regulation loop (plant, observer, ISMC integral; RK4 with the controller at
# every stage, dt = 1 ms), its constants written by `cargo run --release --example c_anchor`;
# it first checks itself against twip's loop state at t = 10 s (to 1e-12) and then times
# 10 s segments restarted from x0 (`seg`). ANCHOR_DIR, if given, is another C anchor with the
# same interface (a `step.c` taking `seg N` and printing `ns/iter`, and optionally a
# `batch.c` printing `ns/copy-step`), timed beside it. twip's numbers are criterion medians
# of the same 10 s segments (`Run::step, 10 s segment`, `lanes`) and of a 1,000-sample
# Monte-Carlo sweep through `run_sweep` on one thread (`sweep`). Needs gcc.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
other=${1:-}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(cd "$root" && cargo run --quiet --release --example c_anchor) >"$work/twip_loop.h"
gcc -O3 -I "$work" "$root/benches/c-anchor/loop.c" -lm -o "$work/loop"
gcc -O3 -march=native -I "$work" "$root/benches/c-anchor/loop.c" -lm -o "$work/loop_native"
"$work/loop" check
"$work/loop_native" check
if [ -n "$other" ]; then
    [ -f "$other/step.c" ] || { echo "no step.c in $other" >&2; exit 2; }
    gcc -O3 "$other/step.c" -lm -o "$work/step"
    if [ -f "$other/batch.c" ]; then
        gcc -O3 -march=native -mprefer-vector-width=512 "$other/batch.c" -lm -o "$work/batch"
    fi
fi
# One run's number next to `unit` in the program's last line (loop.c prints `123.4 ns/iter`,
# other anchors may print `ns/iter 123.4`).
number() {
    local unit=$1; shift
    "$@" | tail -1 | sed -E -e "s|.*$unit ([0-9]+\.?[0-9]*).*|\1|" -e "s|.*[^0-9.]([0-9]+\.?[0-9]*) $unit.*|\1|"
}
# 9 runs' numbers, one a line.
samples() {
    for _ in 1 2 3 4 5 6 7 8 9; do
        number "$@"
    done
}
# The median of the numbers on standard input.
med() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
# The C programs are timed before twip's benchmarks and again after them, and each figure is
# the median of the 18 runs: this machine's speed drifts over minutes (the same step.c took
# 104 and 162 ns a step in two runs of this script an hour apart), and a ratio of two
# numbers taken minutes apart carries the drift.
c_runs() {
    samples ns/iter "$work/loop" seg 2000000 >>"$work/c_plain"
    samples ns/iter "$work/loop_native" seg 2000000 >>"$work/c_native"
    if [ -n "$other" ]; then
        samples ns/iter "$work/step" seg 2000000 >>"$work/c_other"
        if [ -x "$work/batch" ]; then
            samples ns/copy-step "$work/batch" seg 100000 >>"$work/c_batch"
        fi
    fi
}
c_runs
bench=$(cd "$root" && cargo bench --bench twip -- "10 s segment/regulation|lanes/|sweep/" 2>/dev/null)
# The criterion median of a benchmark, in ns.
crit() {
    echo "$bench" | grep -A1 -F "$1" | grep "time:" | head -1 |
        sed -E 's/.*\[[0-9.]+ [^ ]+ ([0-9.]+) ([^ ]+) .*/\1 \2/' |
        awk '{ s = $1; if ($2 == "ms") s *= 1e6; else if ($2 == "µs" || $2 == "us") s *= 1e3; print s }'
}
twip_step=$(crit "Run::step, 10 s segment/regulation" | awk '{ print $1 / 10000 }')
twip_lanes=$(crit "lanes/simulate_lanes" | awk '{ print $1 / 640064 }')
twip_quiet=$(crit "lanes/simulate_lanes, the same without" | awk '{ print $1 / 640064 }')
twip_scalar=$(crit "lanes/simulate, the same" | awk '{ print $1 / 640064 }')
twip_sweep=$(crit "sweep/run_sweep" | awk '{ print $1 / 10001000 }')
c_runs
c_plain=$(med <"$work/c_plain")
c_native=$(med <"$work/c_native")
ratio() { awk "BEGIN { print $1 / $2 }"; }
flags=$(grep -o -w -E 'avx512f|avx2|fma' /proc/cpuinfo | sort -u | tr '\n' ' ')
printf 'CPU flags: %s\n' "$flags"
printf '%-66s %10s\n' "closed-loop RK4 step, regulation, one core" "ns"
printf '%-66s %10.1f\n' "C loop.c, gcc -O3 (x86-64 baseline)" "$c_plain"
printf '%-66s %10.1f\n' "C loop.c, gcc -O3 -march=native" "$c_native"
if [ -n "$other" ]; then
    c_other=$(med <"$work/c_other")
    printf '%-66s %10.1f  (before twip: %.1f, after: %.1f)\n' "C $other/step.c, gcc -O3" "$c_other" \
        "$(head -9 "$work/c_other" | med)" "$(tail -9 "$work/c_other" | med)"
    if [ -x "$work/batch" ]; then
        printf '%-66s %10.1f\n' "C $other/batch.c, 8 copies (per copy-step)" "$(med <"$work/c_batch")"
    fi
fi
printf '%-66s %10.1f  (%.2f × loop.c)\n' "twip Run::step, with its sample" "$twip_step" "$(ratio "$twip_step" "$c_plain")"
printf '%-66s %10.1f\n' "twip simulate, one run at a time, with the indices" "$twip_scalar"
printf '%-66s %10.1f  (%.2f × loop.c)\n' "twip simulate_lanes, 8 lanes, with the indices (per sample-step)" "$twip_lanes" "$(ratio "$twip_lanes" "$c_plain")"
printf '%-66s %10.1f  (%.2f × loop.c)\n' "twip simulate_lanes, without estimation indices (as a sweep)" "$twip_quiet" "$(ratio "$twip_quiet" "$c_plain")"
printf '%-66s %10.1f  (%.2f × loop.c)\n' "twip run_sweep, 1,000 Monte-Carlo samples, one thread" "$twip_sweep" "$(ratio "$twip_sweep" "$c_plain")"
if [ -n "$other" ]; then
    printf '%-66s %10.2f\n' "twip run_sweep / $other/step.c" "$(ratio "$twip_sweep" "$c_other")"
fi
# Paired, the Monte-Carlo as a user runs it: `twip sweep` of 1,000 samples of regulation.toml
# (50 s at dt = 1 ms: 50,001 sample-steps each; process, set-up and outputs included) on one
# thread, then step.c, five times in turn. Each pair's ratio is taken from two runs seconds
# apart, so the machine's drift over minutes stays out of it; the median of the five.
if [ -n "$other" ]; then
    (cd "$root" && cargo build --quiet --release --bin twip)
    twip_bin="${CARGO_TARGET_DIR:-$root/target}/release/twip"
    ratios=()
    for _ in 1 2 3 4 5; do
        start=$(date +%s%N)
        RAYON_NUM_THREADS=1 "$twip_bin" sweep "$root/configs/regulation.toml" --monte-carlo 1000 \
            --controllers ismc --out "$work/sweep" >/dev/null
        stop=$(date +%s%N)
        cli=$(awk "BEGIN { print ($stop - $start) / (1000 * 50001) }")
        c=$(number ns/iter "$work/step" seg 2000000)
        ratios+=("$(ratio "$cli" "$c")")
        printf '%-66s %10.1f  against %.1f: %.2f\n' "twip sweep --monte-carlo 1000, one thread (pair)" "$cli" "$c" \
            "$(ratio "$cli" "$c")"
    done
    printf '%-66s %10.2f\n' "twip sweep / $other/step.c, median of the pairs" \
        "$(printf '%s\n' "${ratios[@]}" | med)"
fi
