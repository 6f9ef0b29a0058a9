#!/usr/bin/env bash
# The Python package (python/, distribution `twip-sim`): a fresh virtual environment,
# `pip install ./python` with gymnasium, numpy and pytest from PyPI, then its tests, which
# compare it with the CLI (`TWIP_BIN`, the release binary the CI has built).
set -euo pipefail
cd "$(dirname "$0")/.."
# The binding crate is its own workspace: its own fmt and clippy.
cargo fmt --manifest-path python/Cargo.toml -- --check
cargo clippy --locked --manifest-path python/Cargo.toml --all-targets -- -D warnings
venv=target/py-venv
rm -rf "$venv"
if ! python3 -m venv "$venv"; then
    apt-get update -qq && apt-get install -y -qq python3-venv
    python3 -m venv "$venv"
fi
"$venv/bin/pip" install -q --upgrade pip
"$venv/bin/pip" install -q ./python gymnasium numpy pytest hypothesis mypy
# The stubs against the extension as built (names, signatures, defaults).
(cd target && "$OLDPWD/$venv/bin/python" -m mypy.stubtest twip._twip)
# The binary the tests compare with: the CI's release build (.ci/release.sh).
source .ci/release.sh
TWIP_BIN=${TWIP_BIN:-$(twip_release)}
# From outside python/, so that the installed package is the one imported.
(cd target && TWIP_BIN="$TWIP_BIN" "$OLDPWD/$venv/bin/pytest" -q "$OLDPWD/python/tests")
echo "python.sh: passed"
