# Sourced by the CI scripts and the replay and chain scripts: `twip_release` builds the release
# profile once for everything CI runs from it (the binary and the examples, in one cargo
# invocation, so that the two feature sets are one and nothing is built twice), and prints
# the path of the binary. It honours CARGO_TARGET_DIR (and a target-dir in .cargo/config),
# as cargo itself reports it.
twip_target_dir() {
  cargo metadata --format-version 1 --no-deps --offline 2>/dev/null |
    python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])'
}
twip_release() {
  local root
  root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
  (cd "$root" && cargo build --locked --quiet --release --bins --examples) >&2
  printf '%s/release/twip\n' "$(cd "$root" && twip_target_dir)"
}
