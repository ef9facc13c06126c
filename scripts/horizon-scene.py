#!/usr/bin/env python3
"""Writes assets/scenes/bench/horizon.toml, the cascades bench scene (issue 17): an 800 m ground
under a sun (direction (0.5, -0.6, -0.4)), the camera at eye height (1.7 m) looking along the
ground, and 300 pillars (cylinders 0.6 m wide, 2 m tall) in the camera's view from 2 m to the
horizon, spaced so that near and far both have casters (log-uniform in distance). Deterministic
(a fixed LCG), so the file is the same each time: `scripts/horizon-scene.py [OUT]`."""
import math
import sys


def lcg(state):
    state = (state * 6364136223846793005 + 1442695040888963407) % (1 << 64)
    return state, (state >> 11) / float(1 << 53)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "assets/scenes/bench/horizon.toml"
    lines = [
        "# Bench (S19): sun shadows at every distance (issue 17, cascades). An 800 m ground, a sun",
        "# (direction (0.5, -0.6, -0.4)), the camera at eye height looking along the ground, 300",
        "# pillars (0.6 m wide, 2 m tall) from 2 m to the horizon. One fitted box would be 2.6 km",
        "# wide here (2.6 m texels at 1024²); the cascades keep texels of centimetres near the camera.",
        "# Written by scripts/horizon-scene.py.",
        "",
        "[scene]",
        'shading = "blinn-phong"',
        "background = [0.45, 0.6, 0.8]",
        "",
        "[camera]",
        "position = [0.0, 1.7, 0.0]",
        "target = [0.0, 1.2, -10.0]",
        "fov_y_deg = 45.0",
        "",
        "[[lights]]",
        'type = "directional"',
        'name = "sun"',
        "direction = [0.5, -0.6, -0.4]",
        "colour = [1.0, 0.95, 0.85]",
        "ambient_strength = 0.15",
        "",
        "[[materials]]",
        'name = "ground"',
        "diffuse = [0.55, 0.6, 0.45]",
        "specular = [0.0, 0.0, 0.0]",
        "",
        "[[materials]]",
        'name = "stone"',
        "diffuse = [0.8, 0.78, 0.74]",
        "specular = [0.1, 0.1, 0.1]",
        "shininess = 16",
        "",
        "[[objects]]",
        'name = "ground"',
        'primitive = "plane"',
        "scale = [800.0, 1.0, 800.0]",
        'material = "ground"',
    ]
    state = 17
    for i in range(300):
        state, a = lcg(state)
        state, b = lcg(state)
        distance = 2.0 * math.exp(a * math.log(390.0 / 2.0))
        # Within the view (about 70° across at 16:9) around -Z; the near ones (closer than
        # 20 m) beside the view's middle, so that they do not hide the far ones.
        angle = (b - 0.5) * math.radians(70.0)
        if distance < 20.0:
            side = 1.0 if b >= 0.5 else -1.0
            angle = side * math.radians(28.0 + 12.0 * abs(2.0 * b - 1.0))
        x, z = distance * math.sin(angle), -distance * math.cos(angle)
        lines += [
            "",
            "[[objects]]",
            f'name = "pillar {i}"',
            'primitive = "cylinder"',
            f"position = [{x:.3f}, 1.0, {z:.3f}]",
            "scale = [0.6, 2.0, 0.6]",
            'material = "stone"',
        ]
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
