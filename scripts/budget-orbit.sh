#!/usr/bin/env bash
# Issue 11 item 4: the shadow budget re-decided as the camera moves. lights-256 with every light
# shadowed (256 × 6 layers at 256²) within max_layers = 600 (100 lights' maps), the camera
# orbiting the scene in the viewer's benchmark mode (under Xvfb where there is no display).
# Prints the viewer's report (its last lines count the re-decisions, in place or with new shadow
# resources, and their CPU time), then how many lights each re-decision moved and how soon a
# light that gained its maps lost them again (the flicker the hysteresis is there to prevent).
#   scripts/budget-orbit.sh [FRAMES] [BINARY]
set -euo pipefail
cd "$(dirname "$0")/.."
frames="${1:-120}"
bin="$(realpath "${2:-target/release/ashlight}")"
out=perf-out; mkdir -p "$out"
scene="$out/budget-orbit.toml"
sed -e 's/cast_shadows = false/cast_shadows = true/' \
    -e 's/^\[camera\]$/[scene.shadows]\nresolution = 256\nmax_layers = 600\n\n[camera]/' \
    -e 's/^position = \[0.0, 36.0, 27.0\]$/position = [0.0, 14.0, 16.0]/' \
    assets/scenes/bench/lights/lights-256.toml > "$scene"
run=("$bin" view "$scene" --frames "$frames" --camera-path orbit --width 640 --height 360)
if [ -z "${DISPLAY:-}" ] && [ -z "${WAYLAND_DISPLAY:-}" ]; then run=(xvfb-run -a "${run[@]}"); fi
RUST_LOG=info "${run[@]}" > "$out/budget-orbit.txt" 2> "$out/budget-orbit.log"
cat "$out/budget-orbit.txt"
python3 - "$out/budget-orbit.log" <<'PY'
import re, sys
moves, gained_at, lost_at, kept_for = [], {}, {}, []
for k, line in enumerate(l for l in open(sys.argv[1]) if "re-decided for the camera" in l):
    m = re.search(r"(\d+) light\(s\) gained their shadow \((.*?)\), (\d+) lost it \((.*?)\) \(", line)
    gained = [int(x) for x in re.findall(r'(\d+) "', m.group(2))]
    lost = [int(x) for x in re.findall(r'(\d+) "', m.group(4))]
    moves.append(int(m.group(1)))
    for l in lost:
        if l in gained_at:
            kept_for.append(k - gained_at.pop(l))
    for g in gained:
        gained_at[g] = k
if moves:
    print(f"lights moved per re-decision: mean {sum(moves) / len(moves):.1f}, max {max(moves)}")
    kept_for.sort()
    once = sum(1 for d in kept_for if d == 1)
    print(f"a light that gained its maps kept them for {len(kept_for)} spells before losing them: "
          f"shortest {kept_for[:5]} re-decisions, {once} lost at the very next re-decision")
PY
