#!/usr/bin/env bash
# Instructions per frame under callgrind: an A/B measure that the machine's minute-to-minute speed
# does not move. On this project's shared 2-core machines the same binary's frame time moves by
# ±25 % between minutes (docs/PERF.md, "Instructions per frame"), wall and CPU time alike, while
# the instruction count of the same work, on an otherwise idle machine, is the same to under a
# thousandth. A thread that waits by polling counts its polls, so measure with nothing else
# running. Mesa keeps compiled shaders in its disk cache (~/.cache/mesa_shader_cache), so a
# binary whose shaders are new compiles them in its first run, which then reads as a start-up
# twice as long (a negative "per frame"); under valgrind the JIT sees other CPU features than
# natively, so its entries are its own: each binary first runs once, uncounted, under valgrind.
# Each binary runs `ashlight profile` twice under valgrind's callgrind, with 5 and with 1 timed
# frames after the same warm-up (every pipeline, the light slots' included, is built in the
# warm-up), and the difference over 4 is what one frame executes: the driver's rasteriser, the
# JIT-compiled shaders and our CPU side, every thread. Two binaries run side by side (callgrind
# runs one thread at a time, so two fill the two cores). About 3 minutes for two binaries on the
# default scene at 640×360. Instructions are not time (a texel read costs more than an add): this
# ranks changes of the same kind of work beside the frame-time ratios (scripts/ratios.sh).
#   [WARMUP=N] scripts/instructions.sh BINARY [OTHER_BINARY] -- [profile arguments: SCENE, --width, ...]
# (WARMUP: warm-up frames, 6 unless given; more where a scene's light slots need more pipelines
# than 6 frames build, SLOTTED_BUILDS_PER_FRAME in src/render/mod.rs.)
set -euo pipefail
cd "$(dirname "$0")/.."
bins=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do bins+=("$1"); shift; done
[ $# -gt 0 ] && shift
[ ${#bins[@]} -ge 1 ] || { echo "usage: $0 BINARY [OTHER_BINARY] -- [profile arguments]" >&2; exit 2; }
command -v valgrind >/dev/null || { echo "$0: valgrind is not installed (apt-get install valgrind)" >&2; exit 1; }
count() {
  valgrind --tool=callgrind --callgrind-out-file=/dev/null "$1" profile "${@:3}" --frames "$2" --warmup "${WARMUP:-6}" 2>&1 \
    | sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
}
per_frame() {
  local one five
  # Fills the shader cache (above); not counted.
  valgrind --tool=none "$1" profile "${@:2}" --frames 1 --warmup "${WARMUP:-6}" >/dev/null 2>&1 || true
  one=$(count "$1" 1 "${@:2}")
  five=$(count "$1" 5 "${@:2}")
  [ -n "$one" ] && [ -n "$five" ] || { echo "$1: no instruction count (did the profile run?)" >&2; return 1; }
  python3 -c "print(f'| $1 | {($five - $one) / 4 / 1e6:.1f} | {$one / 1e9:.2f} |')"
}
echo "| binary | M instructions per frame | G instructions, start-up and one frame |"
echo "|---|---:|---:|"
pids=(); outs=()
for bin in "${bins[@]}"; do
  out=$(mktemp); outs+=("$out")
  per_frame "$bin" "$@" > "$out" &
  pids+=($!)
done
status=0
for pid in "${pids[@]}"; do wait "$pid" || status=1; done
for out in "${outs[@]}"; do cat "$out"; rm -f "$out"; done
exit $status
