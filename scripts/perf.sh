#!/usr/bin/env bash
# Reproduces the numbers in docs/PERF.md on whatever Vulkan device is present (lavapipe here;
# on a real GPU the absolute milliseconds mean something). Writes raw outputs to perf-out/.
#   scripts/perf.sh            full runs (200 frames at 1280×720; slow on lavapipe)
#   scripts/perf.sh quick      20 frames at 640×360
set -euo pipefail
cd "$(dirname "$0")/.."
mode="${1:-full}"
if [ "$mode" = quick ]; then size=(--width 640 --height 360); frames=(--frames 20 --warmup 5)
else size=(--width 1280 --height 720); frames=(--frames 200 --warmup 20); fi
out=perf-out
mkdir -p "$out"
cargo build --release --locked
bin=target/release/ashlight
$bin info | tee "$out/info.txt"
run() { local name=$1; shift; echo "== $name"; $bin profile "$@" "${size[@]}" "${frames[@]}" | tee "$out/$name.txt"; }
# Issue 2 baseline: the default scene, 4× MSAA, static shadows (rendered once, cached).
run default-cached
run default-noshadow --no-shadows
run default-rerender --rerender-shadows
for f in hard pcf3 pcf5 pcf7 poisson pcss; do
  run "default-$f" --rerender-shadows --filter "$f"
  run "many-$f" assets/scenes/many-lights.toml --rerender-shadows --filter "$f"
done
run many-noshadow assets/scenes/many-lights.toml --no-shadows
for s in spot directional; do run "$s-rerender" "assets/scenes/$s.toml" --rerender-shadows; done
# Issue 11: the lights-N series, clusters on and off (writes perf-out/lights-series.md).
scripts/lights-series.sh "$( [ "$mode" = quick ] && echo 5 || echo 12 )" "$bin"
# Issue 11 item 4: the shadow budget re-decided along an orbit (writes perf-out/budget-orbit.txt).
scripts/budget-orbit.sh "$( [ "$mode" = quick ] && echo 30 || echo 120 )" "$bin"
# Issue 12: the scale series, batching on and off (writes perf-out/scale-series.md).
scripts/scale-series.sh "$( [ "$mode" = quick ] && echo 5 || echo 10 )" "$bin"
