#!/usr/bin/env bash
# The law you simulate is the law you flash: a twip run's readings replayed through the
# firmware crate on an emulated Cortex-M4F.
#
#   bash firmware/qemu/replay.sh SCENARIO CONTROLLER
#
# Runs `twip run SCENARIO` (that controller alone), builds firmware/qemu/replay for
# thumbv7em-none-eabihf with the law's constants (`twip export --format rust`) and that run's
# readings (trace columns y1..y3, and what the observer was told of the disturbance) compiled
# in, runs it in `qemu-system-arm -machine mps2-an386` with semihosting, and prints one line
# per tick, `f64 K CMD_L CMD_R` from the f64 law, then `f32 K CMD_L CMD_R` from the f32 law fed
# the readings rounded to f32 (numbers in shortest round-trip form), and last `elf PATH`. It
# then checks the lines against the trace's commands (cmd_l, cmd_r): f64 bit for bit at every
# tick, f32 within 1e-3 N·m, and exits 1 otherwise (the check's verdict goes to stderr).
# With --f32-advisory as a third argument, an f32 law beyond 1e-3 N·m is reported (do not
# flash that design's f32 build) but does not fail the replay; the f64 check still does.
#
# Toolchain (Debian's packages): rustc-web, cargo-web, rust-web-src (Rust 1.85 with core's
# source, for -Zbuild-std=core under RUSTC_BOOTSTRAP=1), qemu-system-arm; the linker is the
# rust-lld of the rustup toolchain.
set -euo pipefail
[ $# -eq 2 ] || { [ $# -eq 3 ] && [ "$3" = --f32-advisory ]; } ||
  { echo "usage: $0 SCENARIO CONTROLLER [--f32-advisory]" >&2; exit 2; }
advisory=${3:+1}
root=$(cd "$(dirname "$0")/../.." && pwd)
scenario=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
controller=$2
# shellcheck source=../../.ci/release.sh
source "$root/.ci/release.sh"
twip=${TWIP_BIN:-$(twip_release)}
lld=$(ls "$(rustc --print sysroot)"/lib/rustlib/*/bin/rust-lld 2>/dev/null | head -n1)
[ -x "$lld" ] || { echo "replay.sh: no rust-lld in the rustup toolchain" >&2; exit 1; }
for tool in /usr/bin/cargo /usr/bin/rustc qemu-system-arm; do
  command -v "$tool" >/dev/null || { echo "replay.sh: $tool missing (apt-get install rustc-web cargo-web rust-web-src qemu-system-arm)" >&2; exit 1; }
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The run, with this controller alone.
sed -e "s/^controllers = .*/controllers = [\"$controller\"]/" "$scenario" >"$work/$(basename "$scenario")"
"$twip" run "$work/$(basename "$scenario")" --out "$work/run" >/dev/null
trace=$(ls "$work"/run/*/trace_"$controller".csv)
"$twip" export "$work/$(basename "$scenario")" --controller "$controller" --format rust --out "$work/constants.rs" >/dev/null
applied=$(grep -Eq '^\s*observer_input\s*=\s*"commanded"' "$scenario" && echo 0 || echo 1)

# The data file: the constants, the readings at each tick, what the observer was told.
python3 - "$trace" "$work/constants.rs" "$applied" "$work" <<'PY'
import csv, sys
trace, constants, applied, work = sys.argv[1], sys.argv[2], sys.argv[3] == "1", sys.argv[4]
text = open(constants).read()
period = float(text.split("period: ")[1].split(",")[0])
rows = list(csv.DictReader(open(trace)))
dt = float(rows[1]["t"]) - float(rows[0]["t"])
every = round(period / dt)
ticks = rows[::every]
def arr(values):
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"
readings = [arr([r["y1"], r["y2"], r["y3"]]) for r in ticks]
seen = [arr([r["d_l"], r["d_r"]]) if applied else "[0.0, 0.0]" for r in ticks]
cmds = [(r["cmd_l"], r["cmd_r"]) for r in ticks]
for name, items in (("replay_data.rs", None), ("size_data.rs", 1)):
    n = len(readings) if items is None else items
    with open(f"{work}/{name}", "w") as f:
        f.write(text.replace("pub const CONSTANTS", "const CONSTANTS"))
        f.write(f"static READINGS: [[f64; 3]; {n}] = [{', '.join(readings[:n])}];\n")
        f.write(f"static SEEN: [[f64; 2]; {n}] = [{', '.join(seen[:n])}];\n")
with open(f"{work}/cmds.txt", "w") as f:
    for a, b in cmds:
        f.write(f"{a} {b}\n")
PY

build() { # build DATA_FILE TARGET_DIR: the replay's ELF
  (cd "$root/firmware/qemu/replay" &&
    TWIP_REPLAY_DATA="$1" RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1 \
      CARGO_TARGET_THUMBV7EM_NONE_EABIHF_LINKER="$lld" \
      RUSTFLAGS="-C link-arg=-Tlink.x" \
      /usr/bin/cargo build --quiet --release -Zbuild-std=core \
      --target thumbv7em-none-eabihf --target-dir "$2")
  echo "$2/thumbv7em-none-eabihf/release/twip-replay"
}
elf=$(build "$work/replay_data.rs" "$root/target/replay")
# The law alone: the same program with one reading, for its flash and RAM.
size_elf=$(build "$work/size_data.rs" "$root/target/replay-size")
cp "$size_elf" "$root/target/replay-size/twip-replay-law-only.elf"

# -icount shift=0: one instruction a nanosecond of virtual time, so the 25 MHz core clock's
# SysTick counts 40 instructions a count.
timeout 900 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none \
  -icount shift=0 -semihosting-config enable=on,target=native -kernel "$elf" >"$work/qemu.out"
grep -v '^#' "$work/qemu.out"
echo "elf $elf"
awk '/^# systick/ { printf "replay.sh: instructions per update (QEMU -icount, SysTick x 40): f64 %.0f, f32 %.0f\n", $4 * 40 / $8, $6 * 40 / $8 }' "$work/qemu.out" >&2
size=$(command -v llvm-size || command -v size)
"$size" "$root/target/replay-size/twip-replay-law-only.elf" | awk 'NR == 2 { printf "replay.sh: the program with the law alone (one reading): text %d B, data %d B, bss %d B\n", $1, $2, $3 }' >&2

python3 - "$work/qemu.out" "$work/cmds.txt" "$controller" "${advisory:-0}" <<'PY' >&2
import sys
out, cmds, controller = open(sys.argv[1]).read().split("\n"), sys.argv[2], sys.argv[3]
advisory = sys.argv[4] == "1"
want = [tuple(float(v) for v in l.split()) for l in open(cmds) if l.strip()]
f64 = [l.split() for l in out if l.startswith("f64 ")]
f32 = [l.split() for l in out if l.startswith("f32 ")]
bad = [k for k, (l, w) in enumerate(zip(f64, want)) if (float(l[2]), float(l[3])) != w]
worst = max(abs(float(l[i]) - w[i - 2]) for l, w in zip(f32, want) for i in (2, 3))
f64_ok = len(f64) == len(want) == len(f32) and not bad
f32_ok = worst <= 1e-3
ok = f64_ok and (f32_ok or advisory)
print(f"replay.sh: {controller}: {len(want)} ticks; f64 bit for bit at {len(want) - len(bad)} of "
      f"{len(f64)}; f32 within {worst:.3e} N·m (≤ 1e-3){'' if ok else ' — FAILED'}")
if f64_ok and not f32_ok and advisory:
    print(f"replay.sh: {controller}: the f32 law departs {worst:.3e} N·m from the f64 law on "
          "this design: flash its f64 build, not its f32 one")
if bad:
    print(f"replay.sh: first f64 mismatch at tick {bad[0]}: {f64[bad[0]]} vs {want[bad[0]]}")
sys.exit(0 if ok else 1)
PY
