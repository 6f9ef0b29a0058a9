#!/usr/bin/env bash
# The firmware crate on its target: builds twip-firmware for thumbv7em-none-eabihf (no_std,
# Debian's Rust 1.85) and replays configs/hardware.toml through it on an emulated Cortex-M4F
# (firmware/qemu/replay.sh) for the ISMC and the anti-windup ISMC, each checked against the
# simulator's trace (f64 bit for bit, f32 within 1e-3 N·m). Installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
need=()
for p in rustc-web cargo-web rust-web-src qemu-system-arm; do
  dpkg -s "$p" >/dev/null 2>&1 || need+=("$p")
done
if [ ${#need[@]} -gt 0 ]; then
  echo "firmware.sh: installing ${need[*]} from Debian's packages"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi
RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1 /usr/bin/cargo build --quiet --release -Zbuild-std=core \
  --target thumbv7em-none-eabihf -p twip-firmware --target-dir target/thumb
RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1 /usr/bin/cargo build --quiet --release -Zbuild-std=core \
  --target thumbv7em-none-eabihf -p twip-firmware --example balance --target-dir target/thumb
echo "firmware.sh: twip-firmware and its balance example build for thumbv7em-none-eabihf with $(/usr/bin/rustc --version)"
for law in ismc ismc_antiwindup; do
  bash firmware/qemu/replay.sh configs/hardware.toml "$law" >"target/replay-$law.txt"
  tail -n 1 "target/replay-$law.txt"
done
