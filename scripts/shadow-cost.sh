#!/usr/bin/env bash
# Shadow cost per item of issue 10, as docs/PERF.md reports it: for each scene, the frame time
# (median over the timed frames) without shadows, with every skip on (maps cached and
# re-rendered), and with each shadow skip turned off in turn (maps cached), each as a ratio to the
# unshadowed frame of the same run, 4× MSAA. On lavapipe compare the ratios; absolute times only
# on a real GPU.
#   scripts/shadow-cost.sh [WIDTH HEIGHT [FRAMES [SCENE...]]]
set -euo pipefail
cd "$(dirname "$0")/.."
w="${1:-1280}"; h="${2:-720}"; frames="${3:-24}"
shift $(( $# < 3 ? $# : 3 ))
scenes=("$@"); [ ${#scenes[@]} -eq 0 ] && scenes=(../shared/bench/peer-scene.toml default)
cargo build --release --locked --bin ashlight >/dev/null
median() { sed -n 's/^frame time: median \([0-9.]*\) ms.*/\1/p'; }
echo "| scene | ${w}×$h | ms | ÷ no shadows |"
echo "|---|---|---:|---:|"
for scene in "${scenes[@]}"; do
  arg=(); [ "$scene" != default ] && arg=("$scene")
  run() { target/release/ashlight profile "${arg[@]}" --width "$w" --height "$h" --frames "$frames" --warmup 6 "$@" | median; }
  none=$(run --no-shadows)
  row() { echo "| $(basename "$scene" .toml) | $1 | $2 | $(python3 -c "print(f'{$2 / $none:.2f}')") |"; }
  row "no shadows" "$none"
  row "all skips on, cached" "$(run)"
  row "all skips on, re-rendered" "$(run --rerender-shadows)"
  for skip in shadow-hierarchy shadowed-transparent pcf-taps; do
    row "--skip-off $skip, cached" "$(run --skip-off "$skip")"
  done
  row "--skip-off shadow-hierarchy,shadowed-transparent,pcf-taps, cached" \
    "$(run --skip-off shadow-hierarchy --skip-off shadowed-transparent --skip-off pcf-taps)"
done
