#!/usr/bin/env bash
# The page `twip view` writes, in a real browser: runs configs/hardware.toml, writes its page,
# and drives Debian's headless Chromium over the DevTools protocol
# (tests/browser/view_check.py: no script error, every controller named, the time advancing,
# the drawn pitch the trace's to 1e-3 rad, seeking by a click and by the scrubber, a screenshot
# that is not blank, no network address, at most 5 MB). The screenshot is kept as
# target/ci-out/view.png. Installs chromium-headless-shell when it is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v chromium-headless-shell >/dev/null 2>&1; then
  echo "view.sh: installing chromium-headless-shell from Debian's packages"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends chromium-headless-shell >/dev/null
fi
bin=${TWIP_BIN:?TWIP_BIN: the release binary (.ci/release.sh)}
out=target/ci-out/view
rm -rf "$out"
"$bin" run configs/hardware.toml --out "$out" --view >/dev/null
python3 tests/browser/view_check.py "$out/hardware/view.html" "$out/hardware" \
  --screenshot target/ci-out/view.png
# The paper's page over a parent folder: four scenarios in one page, a scenario menu.
"$bin" paper --every 10 --out "$out/paper" >/dev/null
"$bin" view "$out/paper" >/dev/null
python3 tests/browser/view_check.py "$out/paper/view.html" "$out/paper/regulation"
# A sweep's folder: the share held per controller over the torque limit.
sed -e 's/^t_end = 50.0/t_end = 3.0/' configs/hardware.toml >"$out/hw3.toml"
"$bin" sweep "$out/hw3.toml" --set actuator.torque_limit=2:10:5 --out "$out/sweep" >/dev/null || [ $? -eq 1 ]  # 1: not every run held
"$bin" view "$out/sweep" >/dev/null
python3 tests/browser/view_check.py "$out/sweep/view.html" "$out/sweep/hardware"
