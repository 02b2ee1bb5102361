#!/usr/bin/env bash
# A crate that depends on iivs with `default-features = false` (the lean library: dynamics,
# planar task, camera, controllers) must not have the CLI's, figures', animation's, sweeps' or
# TOML scenarios' crates in its dependency tree. Fails naming any that is there.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
dep="$(mktemp -d)"
trap 'rm -rf "$dep"' EXIT
mkdir -p "$dep/src"
cat > "$dep/Cargo.toml" <<TOML
[package]
name = "lean-dependent"
version = "0.1.0"
edition = "2021"

[dependencies]
iivs = { path = "$repo", default-features = false }

[workspace]
TOML
echo 'fn main() {}' > "$dep/src/main.rs"
# The lock file of the repository pins the same versions the suite was tested with.
cp "$repo/Cargo.lock" "$dep/Cargo.lock"
tree="$(cargo tree --manifest-path "$dep/Cargo.toml" -e normal --prefix none)"
heavy="$(grep -oE '^(clap|plotters|plotters-backend|ab_glyph|gif|rayon|ctrlc|toml|rand|serde_json) ' <<<"$tree" | sort -u | tr -d ' ' | tr '\n' ' ' || true)"
if [ -n "$heavy" ]; then
    echo "lean tree: default-features = false still pulls in: $heavy" >&2
    exit 1
fi
direct="$(cargo tree --manifest-path "$dep/Cargo.toml" -e normal --depth 2 --prefix none | sed -n '3,$p' | sort -u | tr '\n' ';')"
echo "lean tree: $(sort -u <<<"$tree" | grep -c .) crates, none of the CLI's; iivs's own: $direct"
