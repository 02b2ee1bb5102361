#!/usr/bin/env bash
# Regenerates the figures and summaries under docs/ from the current code (release build).
#   scripts/regenerate_docs.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
iivs=target/release/iivs
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
run() { # NAME ARGS...: simulate into a scratch folder, keep the summary, the figures and
  # (runs given --animate) the animation
  local name="$1"; shift
  "$iivs" simulate "$@" --out "$tmp/$name" >/dev/null || true
  mkdir -p "docs/$name"
  rm -f "docs/$name"/*.png "docs/$name/summary.json" "docs/$name/animation.gif"
  cp "$tmp/$name"/*.png "$tmp/$name/summary.json" "docs/$name/"
  if [ -f "$tmp/$name/animation.gif" ]; then cp "$tmp/$name/animation.gif" "docs/$name/"; fi
  echo "docs/$name: $(grep -o '"max_ec_norm_last_quarter": [^,]*' "docs/$name/summary.json")"
}
run section5 --animate
run section5_estimated --set 'servo.image_velocity="model"'
run section5_sampled_1ms --set 'sim.mode="sampled"' --set 'robust.smoothing="implicit"' \
  --set sim.control_period=1e-3
run zebra_cascade scenarios/zebra_zero_cascade.toml --set sim.duration=60 --animate
run ur5_planar scenarios/ur5_planar.toml --set sim.duration=60
run zebra_section6 scenarios/zebra_zero_section6.toml --set sim.duration=60
run zebra_section6_backlash scenarios/zebra_zero_section6.toml --set sim.duration=60 \
  --set 'experiment.backlash=[0.03,0.03]'
