#!/usr/bin/env bash
# Side by side: the hand-written C closed loop (the project's speed anchor, kept outside this
# repository) against twip's step and lane engine, on this machine, one core.
#
#   benches/c-anchor/run.sh [ANCHOR_DIR]     (default: $TWIP_C_ANCHOR, else ../shared/anchors/c-step)
#
# The anchor's step.c is the regulation loop with the design's products as constants, restarted
# from x0 every 10 s (`seg`); batch.c steps 8 copies at once. twip's numbers are criterion
# medians of the same 10 s segments (`Run::step, 10 s segment`, `lanes`) and of a 1,000-sample
# Monte-Carlo sweep through `run_sweep` on one thread (`sweep`). Needs gcc.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
anchor=${1:-${TWIP_C_ANCHOR:-$root/../shared/anchors/c-step}}
[ -f "$anchor/step.c" ] || { echo "no step.c in $anchor: pass the anchor's folder" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
gcc -O3 "$anchor/step.c" -lm -o "$work/step"
gcc -O3 -march=native "$anchor/step.c" -lm -o "$work/step_native"
gcc -O3 -march=native -mprefer-vector-width=512 "$anchor/batch.c" -lm -o "$work/batch"
gcc -O3 -march=native -mprefer-vector-width=512 -ffp-contract=off "$anchor/batch.c" -lm -o "$work/batch_nofma"
# The median of 9 runs of the number after `field` in the program's last line.
median() {
    local field=$1; shift
    for _ in 1 2 3 4 5 6 7 8 9; do "$@" | tail -1 | sed -E "s|.*$field ([0-9.]+).*|\1|"; done | sort -g | sed -n 5p
}
c_plain=$(median ns/iter "$work/step" seg 2000000)
c_native=$(median ns/iter "$work/step_native" seg 2000000)
c_batch=$(median ns/copy-step "$work/batch" seg 100000)
c_batch_nofma=$(median ns/copy-step "$work/batch_nofma" seg 100000)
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
printf '%-62s %10s\n' "closed-loop RK4 step, regulation, one core" "ns"
printf '%-62s %10.1f\n' "C step.c, gcc -O3 (x86-64 baseline)" "$c_plain"
printf '%-62s %10.1f\n' "C step.c, gcc -O3 -march=native" "$c_native"
printf '%-62s %10.1f  (%.2f × C baseline)\n' "twip Run::step (x86-64 baseline build), with its sample" "$twip_step" "$(awk "BEGIN { print $twip_step / $c_plain }")"
printf '%-62s %10.1f\n' "twip simulate, one run at a time, with the indices" "$twip_scalar"
printf '%-62s %10.1f\n' "C batch.c, 8 copies, AVX-512, FMA (per copy-step)" "$c_batch"
printf '%-62s %10.1f\n' "C batch.c, 8 copies, AVX-512, no FMA (per copy-step)" "$c_batch_nofma"
printf '%-62s %10.1f  (%.2f × C baseline step)\n' "twip simulate_lanes, 8 lanes, with the indices (per sample-step)" "$twip_lanes" "$(awk "BEGIN { print $twip_lanes / $c_plain }")"
printf '%-62s %10.1f  (%.2f × C baseline step)\n' "twip simulate_lanes, without estimation indices (as a sweep)" "$twip_quiet" "$(awk "BEGIN { print $twip_quiet / $c_plain }")"
printf '%-62s %10.1f  (%.2f × C baseline step)\n' "twip run_sweep, 1,000 Monte-Carlo samples, one thread" "$twip_sweep" "$(awk "BEGIN { print $twip_sweep / $c_plain }")"
