#!/usr/bin/env bash
# The firmware crate on its target: builds twip-firmware for thumbv7em-none-eabihf (no_std,
# Debian's Rust) and replays configs/hardware.toml through it on an emulated Cortex-M4F
# (firmware/qemu/replay.sh) for the ISMC and the anti-windup ISMC, each checked against the
# simulator's closed loop in its precision (f64 and f32, each bit for bit); builds the C example
# (firmware/c) with arm-none-eabi-gcc and runs it there. Installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
need=()
for p in rustc-web cargo-web rust-web-src qemu-system-arm gcc-arm-none-eabi libnewlib-arm-none-eabi; do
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
# The C example: main.c over the f32 C API, linked for the Cortex-M4F, its commands the host's.
for law in ismc ismc_antiwindup; do
  bash firmware/c/run.sh configs/hardware.toml "$law"
done
# A delay of three periods (a bus and a driver's own loop): the readings and the commands the
# law computed from them are the same replay, the delay acting after the command.
sed -e 's/^delay = 0.004 /delay = 0.012 /' -e 's/^t_end = 50.0/t_end = 10.0/' configs/hardware.toml \
  >target/hardware_delay3.toml
grep -q '^delay = 0.012 ' target/hardware_delay3.toml
bash firmware/qemu/replay.sh target/hardware_delay3.toml ismc >target/replay-ismc-delay3.txt
tail -n 1 target/replay-ismc-delay3.txt
# README's chain from a robot's log to a flashed law, replay included.
rm -rf target/chain
bash examples/identify/chain.sh target/chain
