#!/usr/bin/env bash
# Instructions executed, counted by valgrind's callgrind: a figure that does not move with the
# machine's load, for telling a change of a few per cent from noise on a shared machine (the
# times of benches/peer and benches/c-anchor move by a fifth from hour to hour there).
#
#   benches/instructions/run.sh [TWIP_BINARY]
#
# Counts, for the binary given (by default target/release/twip, built if missing):
#   - `twip run` of the continuous scenario (0.3 sin t and 0.3 cos t), ISMC only, 50 s, no
#     trace rows but the first and last: the scalar loop of benches/peer;
#   - `twip sweep` of the regulation scenario, 16 Monte-Carlo samples × 50 s on one thread:
#     the lane engine of benches/c-anchor (two batches of eight lanes).
# valgrind runs the binary on a simulated CPU that reports AVX2 and FMA but not AVX-512, so
# the counts are those of the AVX2 path on any machine. Needs valgrind (apt-get install
# valgrind); CI does not run it.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=${1:-"$root/target/release/twip"}
if [ ! -x "$bin" ]; then
    cargo build --release --quiet --manifest-path "$root/Cargo.toml"
fi
command -v valgrind >/dev/null || { echo "needs valgrind (apt-get install valgrind)" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sed 's/controllers = \["ismc", "state_feedback"\]/controllers = ["ismc"]/' \
    "$root/configs/continuous.toml" >"$work/continuous.toml"
count() {
    valgrind --tool=callgrind --callgrind-out-file="$work/cg.out" "$@" 2>&1 >/dev/null |
        sed -n -E 's/.*Collected : ([0-9]+).*/\1/p'
}
run=$(count "$bin" run "$work/continuous.toml" --out "$work/o" --every 50000)
sweep=$(RAYON_NUM_THREADS=1 count "$bin" sweep "$root/configs/regulation.toml" \
    --monte-carlo 16 --spread uniform:0.2 --out "$work/s")
printf '%-70s %14s %10s\n' "" "instructions" "per step"
printf '%-70s %14d %10.0f\n' "twip run, continuous scenario, ISMC, 50 s (50,001 steps)" "$run" \
    "$(awk "BEGIN { print $run / 50001 }")"
printf '%-70s %14d %10.0f\n' "twip sweep, regulation, 16 samples x 50 s, one thread (per sample-step)" \
    "$sweep" "$(awk "BEGIN { print $sweep / (16 * 50001) }")"
