#!/usr/bin/env bash
# Every shipped scene renders bit-identically at this working tree and at BASE (default HEAD):
# the check a refactor (issue 15) must pass. BASE is checked out into target/baseline-src and
# built into its own target folder (target/baseline, seeded from target/release the first time so
# only ashlight itself compiles); each scene is rendered headless at 128×72, 4× MSAA, with both
# binaries and compared with `ashlight compare` (max |Δ| must be 0). Nothing is committed.
#   scripts/images-unchanged.sh [BASE]
set -euo pipefail
cd "$(dirname "$0")/.."
base="${1:-HEAD}"
root="$PWD"
cargo build --release --locked --bin ashlight
src="$root/target/baseline-src"
if [ -d "$src" ]; then git worktree remove --force "$src"; fi
git worktree add --detach --force "$src" "$base" >/dev/null
trap 'git worktree remove --force "$src" 2>/dev/null' EXIT
if [ ! -d "$root/target/baseline/release" ]; then
  mkdir -p "$root/target/baseline"
  cp -r "$root/target/release" "$root/target/baseline/release"
fi
(cd "$src" && CARGO_TARGET_DIR="$root/target/baseline" cargo build --release --locked --bin ashlight)
out="$root/target/images-unchanged"
rm -rf "$out"; mkdir -p "$out"
scenes=(default assets/scenes/*.toml assets/scenes/bench/*.toml)
status=0
for scene in "${scenes[@]}"; do
  name=$(echo "${scene%.toml}" | sed "s|assets/scenes/||; s|/|-|g; s|^default$|embedded-default|")
  [ "$scene" = assets/scenes/default.toml ] && name=file-default
  arg=(); [ "$scene" != default ] && arg=("$root/$scene")
  if ! "$root/target/baseline/release/ashlight" render "${arg[@]}" -o "$out/$name-base.exr" --width 128 --height 72 --samples 4 >/dev/null 2>&1; then
    echo "new        $name (BASE cannot load it)"
    continue
  fi
  "$root/target/release/ashlight" render "${arg[@]}" -o "$out/$name-new.exr" --width 128 --height 72 --samples 4 >/dev/null
  max=$("$root/target/release/ashlight" compare "$out/$name-base.exr" "$out/$name-new.exr" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["all"]["max_abs"])')
  if [ "$max" = "0" ] || [ "$max" = "0.0" ]; then echo "identical  $name"; else echo "DIFFERENT  $name (max |Δ| $max)"; status=1; fi
done
exit $status
