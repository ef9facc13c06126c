#!/usr/bin/env bash
# Reproduces the skip measurements in docs/PERF.md (S21): for each bench scene the frame time with
# every skip off, every skip on and each skip on alone, plus the overdraw factor; then the
# lights-out-of-range series (4 lights in range plus more out of range: 4, 16, 64, 256 in all).
# Writes raw outputs to perf-out/skips/. Ratios from one run on lavapipe; milliseconds mean
# something only on a real GPU.
#   scripts/skips.sh [WIDTH HEIGHT FRAMES]
set -euo pipefail
cd "$(dirname "$0")/.."
w="${1:-320}"; h="${2:-180}"; n="${3:-10}"
out=perf-out/skips
mkdir -p "$out"
cargo build --release --locked
bin=target/release/ashlight
prof() { $bin profile "$@" --width "$w" --height "$h" --frames "$n" --warmup 3 --rerender-shadows; }
median() { grep -o 'frame time: median [0-9.]*' | awk '{print $4}'; }
echo "| scene | all off ms | all on ms | light-culling | light-range | object-culling | front-to-back | overdraw (on) |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|"
for scene in default assets/scenes/bench/*.toml; do
  arg=(); [ "$scene" = default ] || arg=("$scene")
  name=$(basename "$scene" .toml)
  prof "${arg[@]}" --skip-off all > "$out/$name-off.txt"
  prof "${arg[@]}" > "$out/$name-on.txt"
  row="| $name | $(median < "$out/$name-off.txt") | $(median < "$out/$name-on.txt")"
  for skip in light-culling light-range object-culling front-to-back; do
    # Only this skip on: every other one off.
    others=(); for o in light-culling light-range object-culling front-to-back; do
      [ "$o" = "$skip" ] || others+=(--skip-off "$o"); done
    prof "${arg[@]}" "${others[@]}" > "$out/$name-$skip.txt"
    row="$row | $(median < "$out/$name-$skip.txt")"
  done
  overdraw=$(grep -o 'overdraw (opaque): [0-9.]*' "$out/$name-on.txt" | awk '{print $3}')
  echo "$row | ${overdraw:-n/a} |"
done

# Lights out of range: the many-lights floor and objects, 4 lights in range of the view and the
# rest behind the camera, farther than their range (attenuation 1, 0.7, 1.8: range ≈ 26).
gen() {
  local total=$1 file=$2
  sed -n '/^\[scene\]/,/^fov_y_deg/p' assets/scenes/bench/many-lights.toml > "$file"
  for i in 0 1 2 3; do
    printf '\n[[lights]]\ntype = "point"\nname = "near %d"\nposition = [%d.0, 1.5, %d.0]\ncolour = [1.0, 0.9, 0.8]\nambient_strength = 0.01\ndiffuse_strength = 1.2\nspecular_strength = 1.2\nattenuation = [1.0, 0.35, 0.44]\ncast_shadows = false\n' \
      "$i" $(( (i % 2) * 6 - 3 )) $(( (i / 2) * 6 - 3 )) >> "$file"
  done
  for ((i = 4; i < total; i++)); do
    printf '\n[[lights]]\ntype = "point"\nname = "far %d"\nposition = [%d.0, 2.0, %d.0]\ncolour = [1.0, 1.0, 1.0]\nambient_strength = 0.01\ndiffuse_strength = 1.2\nspecular_strength = 1.2\nattenuation = [1.0, 0.7, 1.8]\ncast_shadows = false\nmarker = false\n' \
      "$i" $(( (i % 16) * 4 - 32 )) $(( 60 + (i / 16) * 4 )) >> "$file"
  done
  sed -n '/^\[\[materials\]\]/,$p' assets/scenes/bench/many-lights.toml >> "$file"
}
echo
echo "| lights (4 in range) | culled | skips on ms | skips off ms |"
echo "|---:|---:|---:|---:|"
for total in 4 16 64 256; do
  file="$out/lights-$total.toml"
  gen "$total" "$file"
  culled=$($bin plan "$file" | grep -o 'lights culled: *\[[^]]*\]' | tr -cd ',' | wc -c)
  [ "$total" -gt 4 ] && culled=$((culled + 1)) || culled=0
  prof "$file" > "$out/lights-$total-on.txt"
  prof "$file" --skip-off all > "$out/lights-$total-off.txt"
  echo "| $total | $culled | $(median < "$out/lights-$total-on.txt") | $(median < "$out/lights-$total-off.txt") |"
done
