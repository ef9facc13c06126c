#!/usr/bin/env python3
"""The mutation pass (docs/RELIABILITY.md): each one-line defect below is applied to a scratch
worktree of HEAD (target/mutants-src, never committed), the tests that should catch it run, and
the table says which failed. A defect no test catches, or one whose line no longer exists (the
code moved: update the pattern), makes the script exit 1.

    scripts/mutants.py            # about 30 minutes on 2 cores; builds into target/baseline
"""
import json, os, shutil, subprocess, sys, time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ROOT = os.path.join(REPO, "target", "mutants-src")
MUTANTS = [
    ("normal matrix -> mat3(model)", "shaders/lit.vert",
     "mat3 normal_matrix = transpose(inverse(mat3(pc.model)));", "mat3 normal_matrix = mat3(pc.model);",
     [("gpu_reference", "unshadowed_shading"), ("gpu_shading", "")]),
    ("specular colour <- diffuse", "shaders/include/lighting.glsl",
     "c.specular = (a * light.specular.rgb + b) * light.specular.w;", "c.specular = (a * light.diffuse.rgb + b) * light.specular.w;",
     [("gpu_shading", ""), ("gpu_reference", "unshadowed_shading")]),
    ("per-fragment range test removed", "shaders/lit.frag",
     "&& distance(light.position.xyz, in_world) > light.attenuation.w)", "&& false)",
     [("gpu_skips", "")]),
    ("spot cone inverted", "shaders/include/lighting.glsl",
     "float c = dot(-l, light.direction.xyz);", "float c = dot(l, light.direction.xyz);",
     [("gpu_shading", "")]),
    ("reduce applied to the direct term", "shaders/lit.frag",
     "colour += s * frame.shading.x * t.ambient\n", "colour += s * frame.shading.x * (t.ambient + t.direct)\n",
     [("gpu_shadows", "three_region"), ("gpu_reference", "every_scene")]),
    ("S10 weights swapped", "shaders/lit.frag",
     "+ (1.0 - s) * ((1.0 - st) * (t.ambient + t.direct) + st * through);", "+ (1.0 - s) * (st * (t.ambient + t.direct) + (1.0 - st) * through);",
     [("gpu_shadows", "coloured_shadows"), ("gpu_shadows", "three_region")]),
    ("receiver-plane sign flipped", "shaders/include/shadow.glsl",
     "sc.dz_duv = receiver_plane(sv, c, ndc, n);", "sc.dz_duv = -receiver_plane(sv, c, ndc, n);",
     [("gpu_shadows", "no_acne"), ("gpu_shadows", "cube_shadow")]),
    ("transmittance (A, B) order swapped", "src/render/shadow/mod.rs",
     "transparent.sort_by(|a, b| a.0.total_cmp(&b.0));", "transparent.sort_by(|a, b| b.0.total_cmp(&a.0));",
     [("gpu_shadows", "coloured_shadows")]),
    ("front-to-back reversed", "src/render/plan.rs",
     "opaque.sort_by(|a, b| a.0.total_cmp(&b.0));", "opaque.sort_by(|a, b| b.0.total_cmp(&a.0));",
     [("--lib", "render::plan")]),
    ("culling a light in range", "src/render/plan.rs",
     "Some((p, r)) if r.is_finite() => Aabb::around(p, r).outside(view_proj),",
     "Some((p, r)) if r.is_finite() => Aabb::around(p, 0.97 * r).outside(view_proj),",
     [("gpu_skips", "")]),
    ("alpha 1 taken as transparent", "src/scene/mod.rs",
     "self.alpha < 1.0", "self.alpha <= 1.0",
     [("--lib", "scene::tests"), ("stress_suite", "")]),
    ("directional light reversed", "shaders/include/lighting.glsl",
     "        l = -light.direction.xyz;\n    } else {\n        vec3 to_light", "        l = light.direction.xyz;\n    } else {\n        vec3 to_light",
     [("gpu_shading", "directional")]),
    ("a light's cast_shadows = false ignored", "src/render/shadow/layers.rs",
     "        if !light.cast_shadows {", "        if false {",
     [("gpu_shadows", "no_shadow_work")]),
]
subprocess.run(["git", "worktree", "remove", "--force", ROOT], cwd=REPO, capture_output=True)
subprocess.run(["git", "worktree", "add", "--detach", "--force", ROOT, "HEAD"], cwd=REPO, check=True)
# The worktree is not beside ../shared, so name the corpus; a skip fails, as in CI.
env = dict(os.environ, ASHLIGHT_NO_SKIPS="1", CARGO_TARGET_DIR=os.path.join(REPO, "target", "baseline"),
           ASHLIGHT_TESTDATA=os.path.join(os.path.dirname(REPO), "shared", "testdata"))
logs = os.path.join(REPO, "target", "mutants")
shutil.rmtree(logs, ignore_errors=True)
os.makedirs(logs)


def run_test(target, filt, log_name):
    """(exit code, failed test names, built) of one test target, with its output logged."""
    args = ["cargo", "test", "--release", "--locked"] + (["--lib"] if target == "--lib" else ["--test", target])
    args += ["--", "--test-threads", "1"] + ([filt] if filt else [])
    p = subprocess.run(args, cwd=ROOT, env=env, capture_output=True, text=True)
    log = p.stdout + p.stderr
    open(os.path.join(logs, log_name), "a").write(log)
    failed = [l.split()[1] for l in log.splitlines() if l.startswith("test ") and l.rstrip().endswith("FAILED")]
    return p.returncode, failed, "could not compile" not in log and "error: failed to run custom build" not in log


# Every listed test must pass without a defect, or a failure would prove nothing about the defect.
for target, filt in sorted({t for m in MUTANTS for t in m[4]}):
    rc, failed, _ = run_test(target, filt, "unmutated.log")
    if rc != 0:
        sys.exit("unmutated tree: %s %s fails (%s); see target/mutants/unmutated.log" % (target, filt, failed))

results = []
for name, path, old, new, tests in MUTANTS:
    full = os.path.join(ROOT, path)
    text = open(full).read()
    if text.count(old) != 1:
        results.append((name, path, "MUTATION NOT APPLIED (pattern found %d times)" % text.count(old), []))
        continue
    open(full, "w").write(text.replace(old, new))
    outcome = []
    try:
        for target, filt in tests:
            t0 = time.time()
            rc, failed, built = run_test(target, filt, "mutant-%d.log" % len(results))
            outcome.append((target, filt, rc, failed, built, round(time.time() - t0)))
            print(name, target, filt, rc, failed, "" if built else "(did not build)", flush=True)
    finally:
        open(full, "w").write(text)
    results.append((name, path, "applied", outcome))
subprocess.run(["git", "worktree", "remove", "--force", ROOT], cwd=REPO, capture_output=True)
json.dump(results, open(os.path.join(logs, "mutants.json"), "w"), indent=1)
print("| defect | where | failing tests |\n|---|---|---|")
escaped = 0
for name, path, status, outcome in results:
    # A defect that does not build is not caught by a test: it counts as escaped.
    caught = ["`%s`: %s" % (t, ", ".join("`%s`" % f.split("::")[-1] for f in failed) or "exit %d" % rc)
              for t, _, rc, failed, built, _ in outcome if rc != 0 and built]
    unbuilt = any(not built for *_, built, _ in outcome)
    if status != "applied" or not caught or unbuilt:
        escaped += 1
    shown = status if status != "applied" else "DID NOT BUILD" if unbuilt else "; ".join(caught) or "NOT CAUGHT"
    print("| %s | `%s` | %s |" % (name, path, shown))
sys.exit(1 if escaped else 0)
