#!/usr/bin/env bash
# The peer scene (../shared/bench/peer-scene.toml, kept unchanged) as docs/PERF.md reports it:
# frame time (median over the timed frames) without shadows, with shadow maps cached, and with
# them re-rendered every frame, at 640×360 and 1280×720, 4× MSAA, and each ratio to the
# unshadowed frame of the same run. With a second binary (for instance the base commit's, as
# scripts/images-unchanged.sh BASE leaves it in target/baseline/release/ashlight), both are run
# interleaved, round by round, so they share the machine's state; ratios are what to compare on
# lavapipe, absolute times only on a real GPU.
#   scripts/peer.sh [OTHER_BINARY] [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
other="${1:-}"
rounds="${2:-2}"
scene=../shared/bench/peer-scene.toml
cargo build --release --locked --bin ashlight >/dev/null
bins=(target/release/ashlight); [ -n "$other" ] && bins+=("$other")
median() { sed -n 's/^frame time: median \([0-9.]*\) ms.*/\1/p'; }
shadow_ms() { awk -F'|' '/^\| shadows \(total\)/ {gsub(/ /, "", $3); print $3}'; }
echo "| round | size | binary | no shadows ms | cached ms (×) | re-rendered ms (×) | shadow passes ms |"
echo "|---:|---|---|---:|---:|---:|---:|"
for round in $(seq "$rounds"); do
  for size in "640 360" "1280 720"; do
    read -r w h <<<"$size"
    for bin in "${bins[@]}"; do
      run() { "$bin" profile "$scene" --width "$w" --height "$h" --frames 40 --warmup 8 "$@"; }
      none=$(run --no-shadows | median)
      cached=$(run | median)
      out=$(run --rerender-shadows)
      rerender=$(echo "$out" | median)
      passes=$(echo "$out" | shadow_ms)
      ratio() { python3 -c "print(f'{$1 / $none:.2f}')"; }
      echo "| $round | ${w}×$h | $bin | $none | $cached ($(ratio "$cached")) | $rerender ($(ratio "$rerender")) | $passes |"
    done
  done
done
