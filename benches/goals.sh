#!/usr/bin/env bash
# The speed goals of docs/performance.md on this machine, in one sitting, with the machine
# they came from: the Monte-Carlo against a C scalar step, the hardware Monte-Carlo against
# the continuous one, `twip run` against python-control, and the vector env against numpy
# and gymnasium's CartPole. Each ratio comes from one run of its own script (each script
# pairs or interleaves its two sides); this one runs them in turn and prints the table.
#
#   benches/goals.sh ANCHOR_DIR          the default build (AVX-512 versions where the CPU
#                                        runs them)
#   benches/goals.sh --avx2 ANCHOR_DIR   the same source without its AVX-512 versions
#                                        (`--cfg twip_no_avx512`, its own target folder): the
#                                        AVX2 + FMA code, on this CPU
#
# ANCHOR_DIR holds the C anchor `step.c` (benches/c-anchor/run.sh says what it must print).
# Needs gcc, python3 with venv, and the crates.io and PyPI registries; 12 minutes (16 with
# --avx2, whose builds start cold) on a 2-vCPU Zen 5 EPYC. CI does not run it: its figures
# are the machine's, not the code's.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
path=default
if [ "${1:-}" = "--avx2" ]; then
    path=avx2
    shift
    export RUSTFLAGS="${RUSTFLAGS:-} --cfg twip_no_avx512"
    export CARGO_TARGET_DIR="$root/target/goals-avx2"
fi
anchor=${1:?usage: benches/goals.sh [--avx2] ANCHOR_DIR}
anchor=$(cd "$anchor" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The machine, and the code the lane engines run on it: the CPU's choice, which `twip
# --version` reports (multiversion asks for Ice Lake's whole AVX-512 set; docs/performance.md).
(cd "$root" && cargo build --quiet --release --bin twip)
bin="${CARGO_TARGET_DIR:-$root/target}/release/twip"
cpu() { grep -m1 "^$1" /proc/cpuinfo | sed 's/.*: //'; }
{
    echo "machine: $(cpu 'model name'), family $(cpu 'cpu family') model $(cpu 'model'), $(nproc) CPUs"
    echo "flags: $(grep -m1 '^flags' /proc/cpuinfo | grep -o -w -E 'avx512f|avx2|fma' | tr '\n' ' ')"
    echo "build: $path, $(rustc --version); $("$bin" --version)"
} | tee "$work/machine"

# The Monte-Carlo against the C step (the pairs of `twip sweep` and step.c).
echo "== benches/c-anchor/run.sh (about 4 minutes)"
bash "$root/benches/c-anchor/run.sh" "$anchor" | tee "$work/anchor"
# The hardware Monte-Carlo against the continuous one, library and CLI (criterion medians).
echo "== criterion: hardware Monte-Carlo (about 2 minutes)"
(cd "$root" && cargo bench --quiet --bench twip -- "hardware Monte-Carlo/" 2>/dev/null) | tee "$work/hardware"
# `twip run` against python-control.
echo "== benches/peer/run.sh (about 1 minute)"
bash "$root/benches/peer/run.sh" | tee "$work/peer"
# The vector env against numpy and CartPole: the package built from this tree, same flags.
echo "== python/bench/bench_env.py (about 4 minutes with the build)"
venv="$root/target/goals-venv-$path"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q "$root/python" gymnasium numpy
(cd "$work" && RAYON_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 \
    "$venv/bin/python" "$root/python/bench/bench_env.py") | tee "$work/env"

# The criterion median of a benchmark in ms (0 when the output lacks it: the table says "?").
median_ms() {
    local line
    line=$(grep -A2 -F "$1" "$work/hardware" | grep -m1 "time:") || { echo 0; return; }
    echo "$line" | sed -E 's/.*\[[0-9.]+ [^ ]+ ([0-9.]+) ([^ ]+) .*/\1 \2/' |
        awk '{ s = $1; if ($2 == "s") s *= 1e3; else if ($2 == "µs" || $2 == "us") s /= 1e3; print s }'
}
last() { { grep -F "$1" "$2" || true; } | tail -1 | awk '{ print $NF }'; }
hw_lib=$(median_ms "run_sweep, hardware,")
dc_lib=$(median_ms "run_sweep, hardware dc_motor,")
reg_lib=$(median_ms "run_sweep, regulation,")
hw_cli=$(median_ms "twip sweep hardware.toml")
reg_cli=$(median_ms "twip sweep regulation.toml")
ratio() { awk "BEGIN { if ($2 > 0) printf \"%.2f\", $1 / $2; else print \"?\" }"; }
env_row=$(awk '$1 == "1024"' "$work/env")
echo
cat "$work/machine"
printf '%-58s %-34s %s\n' "figure" "here" "goal"
printf '%-58s %-34s %s\n' "Monte-Carlo: twip sweep against step.c (median of pairs)" \
    "$(last "median of the pairs" "$work/anchor") ×" "≤ 0.5 ×"
printf '%-58s %-34s %s\n' "Monte-Carlo: criterion run_sweep against step.c" \
    "$(last "twip run_sweep / " "$work/anchor") ×" ""
printf '%-58s %-34s %s\n' "hardware MC against continuous MC (run_sweep)" \
    "$hw_lib / $reg_lib ms = $(ratio "$hw_lib" "$reg_lib") ×" "≤ 1.0 ×"
printf '%-58s %-34s %s\n' "DC-motor hardware MC against torque hardware MC (run_sweep)" \
    "$dc_lib / $hw_lib ms = $(ratio "$dc_lib" "$hw_lib") ×" "≤ 1.1 ×"
printf '%-58s %-34s %s\n' "hardware MC against continuous MC (twip sweep)" \
    "$hw_cli / $reg_cli ms = $(ratio "$hw_cli" "$reg_cli") ×" ""
printf '%-58s %-34s %s\n' "twip run against python-control, RK45 default" \
    "$(grep -F '(RK45)' "$work/peer" | awk '{ print $NF }')" "≥ 100 ×"
printf '%-58s %-34s %s\n' "vector env, 1,024 robots, against numpy" \
    "$(echo "$env_row" | awk '{ print $5 }')" "≥ 10 ×"
printf '%-58s %-34s %s\n' "vector env, 1,024 robots, cost against CartPole's" \
    "$(echo "$env_row" | awk '{ print $7 }')" "moonshot ≤ 1.0 ×"
