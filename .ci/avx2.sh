#!/usr/bin/env bash
# The lane engines' AVX2 + FMA versions, on a machine whose CPU would run their AVX-512 ones:
# the tests that compare lanes with the scalar loop bit for bit (the lane engines, the
# sampled lanes, the env's fleet and task, the plant's steps, sin and cos in lanes, the
# identifier's packed predictor), built with `--cfg twip_no_avx512` in a target folder of
# their own (about 4 minutes on 2 cores). On a CPU without AVX-512 the suite itself has
# already run the AVX2 versions, and this is skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! grep -qw avx512f /proc/cpuinfo; then
  echo "avx2.sh: no AVX-512 here; cargo test ran the AVX2 versions"
  exit 0
fi
RUSTFLAGS="--cfg twip_no_avx512" cargo test --locked --target-dir target/no-avx512 \
  --lib --test it -- lanes:: sampled_lanes:: fleet:: balance:: step:: trig:: predictor::
