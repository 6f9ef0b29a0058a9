#!/usr/bin/env bash
# The law you simulate is the law you flash: a twip run's readings replayed through the
# firmware crate on an emulated Cortex-M4F, each law on its own closed loop.
#
#   bash firmware/qemu/replay.sh SCENARIO CONTROLLER
#
# Runs SCENARIO (that controller alone) twice: with `[sampling] precision = "f64"` and with
# `precision = "f32"`. Builds firmware/qemu/replay for thumbv7em-none-eabihf with the law's
# constants (`twip export --format rust`), the scenario's [excitation] if it has one, and both
# runs' readings compiled in (trace columns y1..y3, and what the observer was told of the
# disturbance), runs it in `qemu-system-arm -machine mps2-an386` with semihosting, and prints
# one line per tick, `f64 K CMD_L CMD_R` from the f64 law fed the f64 run's readings, then
# `f32 K CMD_L CMD_R` from the f32 law fed the f32 run's (numbers in shortest round-trip
# form), and last `elf PATH`. It checks each law's commands against its own run's (cmd_l,
# cmd_r) bit for bit at every tick, and exits 1 otherwise: the simulator runs the firmware
# crate's own code in either precision, so any difference is a defect. It then reports how
# far the f32 closed loop departs from the f64 one over the whole run (the largest pitch,
# position and command differences): what a builder choosing the f32 build needs.
#
# Toolchain (Debian's packages): rustc-web, cargo-web, rust-web-src (Rust 1.85 with core's
# source, for -Zbuild-std=core under RUSTC_BOOTSTRAP=1), qemu-system-arm; the linker is the
# rust-lld of the rustup toolchain.
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 SCENARIO CONTROLLER" >&2; exit 2; }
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

# The two runs, with this controller alone: in f64 and in f32.
python3 - "$scenario" "$controller" "$work" <<'PY'
import os, re, sys, tomllib
scenario, controller, work = sys.argv[1:]
text = open(scenario).read()
# The controllers list, on one line or several.
text = re.sub(r"(?ms)^controllers\s*=\s*\[.*?\]", f'controllers = ["{controller}"]', text,
              count=1)
header = re.search(r"(?m)^\[sampling\][^\n]*$", text)
dotted = re.search(r"(?m)^sampling\.", text)
if not header and not dotted:
    sys.exit("replay.sh: the scenario has no [sampling]: nothing to flash")
# Each precision's file: the scenario's own precision key replaced.
text = re.sub(r"(?m)^(sampling\.)?precision\s*=.*$\n?", "", text)
# (Each in a folder of its own, under the scenario's own file name.)
name = scenario.rsplit("/", 1)[-1]
for p in ("f64", "f32"):
    if header:
        out = re.sub(r"(?m)^(\[sampling\][^\n]*)$", rf'\1\nprecision = "{p}"', text, count=1)
    else:  # dotted keys: a top-level key, before any table
        out = f'sampling.precision = "{p}"\n' + text
    tomllib.loads(out)  # a file that does not parse is this script's fault: stop here
    os.makedirs(f"{work}/{p}", exist_ok=True)
    open(f"{work}/{p}/{name}", "w").write(out)
PY
for p in f64 f32; do
  # (Its notes, the file's name against the scenario's, are kept back unless it fails.)
  "$twip" run "$work/$p/$(basename "$scenario")" --out "$work/run-$p" >/dev/null 2>"$work/run.err" ||
    { cat "$work/run.err" >&2; exit 1; }
done
trace64=$(ls "$work"/run-f64/*/trace_"$controller".csv)
trace32=$(ls "$work"/run-f32/*/trace_"$controller".csv)
"$twip" export "$work/f64/$(basename "$scenario")" --controller "$controller" --format rust \
  --out "$work/constants.rs" >/dev/null 2>"$work/run.err" || { cat "$work/run.err" >&2; exit 1; }
applied=$(grep -Eq '^\s*observer_input\s*=\s*"commanded"' "$scenario" && echo 0 || echo 1)

# The data file: the constants, the excitation, each run's readings at each tick and what its
# observer was told.
python3 - "$trace64" "$trace32" "$work/constants.rs" "$applied" "$work" "$scenario" <<'PY'
import csv, sys, tomllib
trace64, trace32, constants, applied, work, scenario = sys.argv[1:]
applied = applied == "1"
text = open(constants).read()
period = float(text.split("period: ")[1].split(",")[0])
def ticks(trace):
    rows = list(csv.DictReader(open(trace)))
    dt = float(rows[1]["t"]) - float(rows[0]["t"])
    return rows[::round(period / dt)]
def arr(values):
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"
ex = tomllib.load(open(scenario, "rb")).get("excitation")
if ex is None:
    excitation = "None"
else:
    hold = round(ex["hold"] / period)
    excitation = (f"Some(twip_firmware::ExcitationSpec {{ sum: {float(ex['sum'])!r}, "
                  f"difference: {float(ex['difference'])!r}, hold_ticks: {hold}, "
                  f"seed: {int(ex.get('seed', 1))} }})")
data = {}
for name, trace in (("", trace64), ("_F32", trace32)):
    t = ticks(trace)
    data[name] = ([arr([r["y1"], r["y2"], r["y3"]]) for r in t],
                  [arr([r["d_l"], r["d_r"]]) if applied else "[0.0, 0.0]" for r in t],
                  [(r["cmd_l"], r["cmd_r"]) for r in t])
for file, n in (("replay_data.rs", None), ("size_data.rs", 1)):
    with open(f"{work}/{file}", "w") as f:
        f.write(text.replace("pub const CONSTANTS", "const CONSTANTS"))
        f.write(f"const EXCITATION: Option<twip_firmware::ExcitationSpec<f64>> = {excitation};\n")
        for name, (readings, seen, _) in data.items():
            k = len(readings) if n is None else n
            f.write(f"static READINGS{name}: [[f64; 3]; {k}] = [{', '.join(readings[:k])}];\n")
            f.write(f"static SEEN{name}: [[f64; 2]; {k}] = [{', '.join(seen[:k])}];\n")
for name, suffix in (("", "64"), ("_F32", "32")):
    with open(f"{work}/cmds{suffix}.txt", "w") as f:
        for a, b in data[name][2]:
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

python3 - "$work/qemu.out" "$work/cmds64.txt" "$work/cmds32.txt" "$controller" "$trace64" "$trace32" <<'PY' >&2
import csv, struct, sys
out, cmds64, cmds32, controller, trace64, trace32 = sys.argv[1:]
out = open(out).read().split("\n")
def want(path):
    return [tuple(float(v) for v in l.split()) for l in open(path) if l.strip()]
def f32(v):  # the f32 nearest v, as a Python float
    return struct.unpack("f", struct.pack("f", v))[0]
def check(tag, expected):
    got = [l.split() for l in out if l.startswith(tag + " ")]
    # An f32 is printed in f32's shortest form; the trace holds it widened to f64 exactly.
    same = (lambda a, w: f32(a) == w) if tag == "f32" else (lambda a, w: a == w)
    bad = [k for k, (l, w) in enumerate(zip(got, expected))
           if not (same(float(l[2]), w[0]) and same(float(l[3]), w[1]))]
    return len(got) == len(expected) and not bad, got, bad
ok64, got64, bad64 = check("f64", want(cmds64))
ok32, got32, bad32 = check("f32", want(cmds32))
n = len(want(cmds64))
print(f"replay.sh: {controller}: {n} ticks; f64 law on the f64 run bit for bit at "
      f"{len(got64) - len(bad64)} of {n}; f32 law on the f32 run bit for bit at "
      f"{len(got32) - len(bad32)} of {len(want(cmds32))}{'' if ok64 and ok32 else ' — FAILED'}")
for tag, bad, got, w in (("f64", bad64, got64, want(cmds64)), ("f32", bad32, got32, want(cmds32))):
    if bad:
        print(f"replay.sh: first {tag} mismatch at tick {bad[0]}: {got[bad[0]]} vs {w[bad[0]]}")
# The f32 closed loop against the f64 one, over every step of the two runs.
a, b = list(csv.DictReader(open(trace64))), list(csv.DictReader(open(trace32)))
def worst(cols):
    return max(abs(float(r[c]) - float(s[c])) for r, s in zip(a, b) for c in cols)
same_length = len(a) == len(b)
print(f"replay.sh: {controller}: the f32 closed loop against the f64 one over {min(len(a), len(b))} "
      f"steps: pitch within {worst(['x3']):.3e} rad, position within {worst(['x1']):.3e} m, "
      f"command within {worst(['cmd_l', 'cmd_r']):.3e}"
      + ("" if same_length else f" (the runs ended at different steps: {len(a)} and {len(b)} rows)"))
sys.exit(0 if ok64 and ok32 else 1)
PY
