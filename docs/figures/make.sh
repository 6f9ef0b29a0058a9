#!/usr/bin/env bash
# Redraws the figures README shows, from the tool's own runs: `bash docs/figures/make.sh`
# (after `cargo build --release`).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
twip="$root/target/release/twip"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
"$twip" paper --out paper >/dev/null
"$twip" run "$root/configs/hardware.toml" --out hw --view >/dev/null
# The six laws under the paper's continuous disturbance.
sed 's/^controllers = .*/controllers = ["ismc", "state_feedback", "lqr", "smc", "super_twisting", "ismc_antiwindup"]/' \
  "$root/configs/continuous.toml" >family.toml
"$twip" run family.toml --out fam >/dev/null
# The regulation task at Tc = 5 ms with a 5 N·m torque limit.
sed 's/^controllers = .*/controllers = ["ismc", "state_feedback", "ismc_antiwindup"]/' \
  "$root/configs/regulation.toml" >limit5.toml
printf '\n[sampling]\nperiod = 0.005\n\n[actuator]\ntorque_limit = 5.0\n' >>limit5.toml
"$twip" run limit5.toml --out lim >/dev/null
for d in paper hw fam lim; do "$twip" plot "$d" >/dev/null; done
cp paper/fig7_continuous.svg paper/fig9_parameter.svg "$root/docs/figures/"
cp hw/hardware/outputs.svg "$root/docs/figures/hardware_outputs.svg"
cp fam/continuous/outputs.svg "$root/docs/figures/family_continuous.svg"
cp lim/regulation/outputs.svg "$root/docs/figures/limit5_outputs.svg"
# The hardware scenario's page at t = 0.9 s, as headless Chromium shows it (when installed).
if command -v chromium-headless-shell >/dev/null 2>&1; then
  chromium-headless-shell --no-sandbox --disable-gpu --disable-background-networking \
    --disable-component-update --disable-sync --no-first-run --hide-scrollbars \
    --user-data-dir="$work/chromium" --window-size=1280,1240 --virtual-time-budget=2000 \
    --screenshot="$root/docs/figures/view.png" "file://$work/hw/hardware/view.html#t=0.9&pause" \
    2>/dev/null
fi
echo "redrew docs/figures/{fig7_continuous,fig9_parameter,hardware_outputs,family_continuous,limit5_outputs}.svg and view.png"
