#!/usr/bin/env bash
# Issue 12's scale series: the cube-grid scenes (scripts/cubes-scene.py N) and a million-triangle
# sphere grid at 640×360, 4× MSAA, maps re-rendered every frame and cached, batching on and off
# (`--skip-off batching`), in one run: frame time, CPU record time (`ashlight profile`'s CPU
# table) and peak memory (GNU time's maximum resident set). Writes perf-out/scale-series.md.
#   scripts/scale-series.sh [FRAMES] [BINARY]
set -euo pipefail
cd "$(dirname "$0")/.."
frames="${1:-10}"
bin="${2:-target/release/ashlight}"
out=perf-out; mkdir -p "$out"
for n in 64 1024 4096 16383; do scripts/cubes-scene.py "$n" > "$out/cubes-$n.toml"; done
# 1024 spheres of 32 × 16 segments: 1,048,576 triangles.
scripts/cubes-scene.py 1024 --spheres > "$out/spheres-1024.toml"
# One profile run: "frame ms | record ms | peak MiB".
measure() {
  local log="$out/scale-run.txt"
  /usr/bin/time -f "%M" -o "$out/scale-rss.txt" "$bin" profile "$@" --width 640 --height 360 --frames "$frames" --warmup 3 > "$log"
  local frame record rss
  frame=$(sed -n 's/^frame time: median \([0-9.]*\) ms.*/\1/p' "$log")
  record=$(sed -n 's/^| record | \([0-9.]*\) |.*/\1/p' "$log")
  rss=$(awk '{printf "%.0f", $1 / 1024}' "$out/scale-rss.txt")
  echo "$frame | $record | $rss"
}
{
  echo "| scene | re-rendered: frame ms | record ms | peak MiB | cached: frame ms | record ms | peak MiB | re-rendered, batching off: frame ms | record ms | peak MiB |"
  echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
  for scene in cubes-64 cubes-1024 cubes-4096 cubes-16383 spheres-1024; do
    f="$out/$scene.toml"
    echo "| $scene | $(measure "$f" --rerender-shadows) | $(measure "$f") | $(measure "$f" --rerender-shadows --skip-off batching) |"
  done
} | tee "$out/scale-series.md"
