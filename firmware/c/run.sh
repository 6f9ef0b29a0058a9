#!/usr/bin/env bash
# The C example on an emulated Cortex-M4F: builds twip-firmware's static library with the C
# API for thumbv7em-none-eabihf (Debian's Rust with core's source), exports the law of a
# scenario as a C header, compiles and links main.c with arm-none-eabi-gcc (hard-float ABI,
# the FPU, newlib-nano for memcpy), runs it under qemu-system-arm (mps2-an386), and checks
# that its f32 commands are the host build's, bit for bit.
#
#   bash firmware/c/run.sh [SCENARIO [CONTROLLER]]   (default configs/hardware.toml ismc)
#
# Needs: apt-get install rustc-web cargo-web rust-web-src gcc-arm-none-eabi
#        libnewlib-arm-none-eabi qemu-system-arm, and gcc for the host build.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
scenario=${1:-$root/configs/hardware.toml}
controller=${2:-ismc}
# shellcheck source=../../.ci/release.sh
source "$root/.ci/release.sh"
twip=${TWIP_BIN:-$(twip_release)}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$twip" export "$scenario" --controller "$controller" --format c --out "$work/twip_constants.h" >/dev/null

# The static library for the Cortex-M4F (and for the host, to compare with).
(cd "$root" && RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1 /usr/bin/cargo rustc --quiet -p twip-firmware \
  --release --features capi --crate-type staticlib -Zbuild-std=core \
  --target thumbv7em-none-eabihf --target-dir "$root/target/c-thumb")
(cd "$root" && cargo rustc --quiet -p twip-firmware --release --features capi \
  --crate-type staticlib --target-dir "$root/target/c-host")

# The link line: the M4F's hard-float ABI and single-precision FPU, no C start files (startup.c
# is the start-up), unused sections dropped, newlib-nano's libc for memcpy.
arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -O2 -std=c11 \
  -Wall -Werror -ffreestanding -ffunction-sections -fdata-sections -I "$work" \
  -nostartfiles -T "$here/mps2-an386.ld" --specs=nano.specs -Wl,--gc-sections \
  -Wl,--no-warn-execstack "$here/startup.c" "$here/main.c" \
  "$root/target/c-thumb/thumbv7em-none-eabihf/release/libtwip_firmware.a" -lc -lm \
  -o "$work/law.elf"
arm-none-eabi-size "$work/law.elf" | awk 'NR == 2 { printf "c/run.sh: the C example: text %d B, data %d B, bss %d B\n", $1, $2, $3 }'
timeout 60 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none \
  -semihosting-config enable=on,target=native -kernel "$work/law.elf" >"$work/m4.out" 2>&1

# The same main.c on the host, printing with stdio.
printf '#include <stdio.h>\nvoid semihost_puts(const char *s) { fputs(s, stdout); }\n' >"$work/host.c"
gcc -O2 -std=c11 -Wall -Werror -I "$work" "$here/main.c" "$work/host.c" \
  "$root/target/c-host/release/libtwip_firmware.a" -lpthread -ldl -lm -o "$work/host"
"$work/host" >"$work/host.out"
[ -s "$work/m4.out" ] || { echo "c/run.sh: FAILED: the Cortex-M4F printed nothing" >&2; exit 1; }
if ! diff "$work/host.out" "$work/m4.out" >&2; then
  echo "c/run.sh: FAILED: the Cortex-M4F's commands differ from the host's" >&2
  exit 1
fi
echo "c/run.sh: $controller: $(wc -l <"$work/m4.out") updates on the Cortex-M4F equal the host's, bit for bit (f32)"
