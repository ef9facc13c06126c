#!/usr/bin/env bash
# Issue 11's series: the lights-N bench scenes (scripts/lights-scene.py) at 640×360, 4× MSAA,
# clusters on and off (`--skip-off clusters`), frame time and lights visited per pixel, in one
# run (on lavapipe compare the ratios, not the milliseconds). Writes perf-out/lights-series.md.
#   scripts/lights-series.sh [FRAMES] [BINARY]
set -euo pipefail
cd "$(dirname "$0")/.."
frames="${1:-12}"
bin="${2:-target/release/ashlight}"
out=perf-out; mkdir -p "$out"
size=(--width 640 --height 360)
median() { "$bin" profile "$@" "${size[@]}" --frames "$frames" --warmup 3 | sed -n 's/^frame time: median \([0-9.]*\) ms.*/\1/p'; }
per_pixel() { "$bin" render "$@" "${size[@]}" --debug-clusters -o "$out/heat.png" | sed -n 's/^lights visited per pixel: mean \([0-9.]*\), max \([0-9]*\).*/\1 (max \2)/p'; }
{
  echo "| lights | clusters on: frame ms | lights per pixel | clusters off: frame ms | lights per pixel | on ÷ off |"
  echo "|---:|---:|---:|---:|---:|---:|"
  for n in 16 64 256 1024; do
    scene="assets/scenes/bench/lights/lights-$n.toml"
    on=$(median "$scene"); off=$(median "$scene" --skip-off clusters)
    echo "| $n | $on | $(per_pixel "$scene") | $off | $(per_pixel "$scene" --skip-off clusters) | $(python3 -c "print(f'{$on / $off:.2f}')") |"
  done
} | tee "$out/lights-series.md"
