#!/usr/bin/env bash
# README's "From your robot's log to a flashed law", command for command, on the robot of
# this folder: the experiment (robot.toml stands in for the real robot and writes its log),
# the fit from guess.toml, the tuning of the identified robot, the C header, and the replay
# of the tuned law on an emulated Cortex-M4F against the simulated loop.
#
#   bash examples/identify/chain.sh [FOLDER]     (default: a new temporary folder, kept)
#
# Needs the release binary (built if missing; TWIP_BIN names another) and
# firmware/qemu/replay.sh's toolchain.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
# shellcheck source=../../.ci/release.sh
source "$root/.ci/release.sh"
twip=${TWIP_BIN:-$(twip_release)}
work=${1:-$(mktemp -d)}
mkdir -p "$work"
cd "$work"
here="$root/examples/identify"
echo "chain.sh: in $work"
# 1. The experiment: a minute of balancing with the PRBS of [excitation]; its trace is the log.
"$twip" run "$here/robot.toml" --out experiment
# 2. The fit, from what the builder measured and guessed.
"$twip" identify experiment/robot/trace_ismc.csv --scenario "$here/guess.toml" \
    --free 'l,i2,j,i3,sensor.bias[1]' --out identified.toml --plot fit.svg
# 3. A design for the identified robot (a small budget: the chain, not the best design).
"$twip" tune identified.toml --controller ismc_antiwindup --budget 300 --out tuned.toml
# 4. The law's constants for the firmware.
"$twip" export tuned.toml --controller ismc_antiwindup --format c --out twip_law.h
# 5. The tuned law on the emulated Cortex-M4F, each precision tick for tick against its own
#    simulated closed loop (bit for bit), and the f32 loop's departure from the f64 one.
bash "$root/firmware/qemu/replay.sh" tuned.toml ismc_antiwindup >/dev/null
echo "chain.sh: passed"
