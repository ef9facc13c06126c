#!/usr/bin/env bash
# Any scene's shadow cost as docs/PERF.md reports the peer scene's (scripts/peer.sh): the frame
# time (median over the timed frames) without shadows, with shadow maps cached and with them
# re-rendered every frame, 4× MSAA, each as a ratio to the unshadowed frame of the same binary in
# the same round; with a second binary both run interleaved, round by round. On lavapipe compare
# the ratios; absolute times only on a real GPU.
#   scripts/ratios.sh SCENE|default WIDTH HEIGHT [OTHER_BINARY] [ROUNDS] [FRAMES]
# (SCENE and OTHER_BINARY relative to the repository root, or absolute.)
set -euo pipefail
cd "$(dirname "$0")/.."
scene="$1"; w="$2"; h="$3"; other="${4:-}"; rounds="${5:-2}"; frames="${6:-24}"
cargo build --release --locked --bin ashlight >/dev/null
bins=(target/release/ashlight); [ -n "$other" ] && bins+=("$other")
arg=(); [ "$scene" != default ] && arg=("$scene")
median() { sed -n 's/^frame time: median \([0-9.]*\) ms.*/\1/p'; }
echo "| round | binary | no shadows ms | cached ms (×) | re-rendered ms (×) |"
echo "|---:|---|---:|---:|---:|"
for round in $(seq "$rounds"); do
  for bin in "${bins[@]}"; do
    run() {
      local ms
      ms=$("$bin" profile "${arg[@]}" --width "$w" --height "$h" --frames "$frames" --warmup 6 "$@" | median)
      [ -n "$ms" ] || { echo "$bin $*: no frame time" >&2; exit 1; }
      echo "$ms"
    }
    none=$(run --no-shadows)
    cached=$(run)
    rerender=$(run --rerender-shadows)
    ratio() { python3 -c "print(f'{$1 / $none:.2f}')"; }
    echo "| $round | $bin | $none | $cached ($(ratio "$cached")) | $rerender ($(ratio "$rerender")) |"
  done
done
