#!/usr/bin/env bash
# Peer comparison: the continuous-disturbance scenario through python-control and through
# twip, timed and checked against a twip reference at dt = 0.1 ms, in one run.
# Needs python3 with venv and the PyPI registry; CI does not run it.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
venv="$root/target/peer-venv"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q control numpy scipy
cargo build --release --manifest-path "$root/Cargo.toml" -q
"$venv/bin/python" "$root/benches/peer/peer.py" "${CARGO_TARGET_DIR:-$root/target}/release/twip" "$root/configs/continuous.toml" "$work"
