"""Compares what Blender's and three.js's glTF importers make of each file with what cyclify
meant (FILE.ours.json), and checks the loop conventions: joint names kept, an explicit closing
key at (keys - 1) / fps equal to the first pose moved on the ground by the loop delta (or the
first pose itself in place), no pop when a player wraps an in-place loop by time.
With --require blender,three a missing FILE.blender.json or FILE.three.json (the engine did not
run) is a failure, not a skipped comparison. Exits non-zero when a check fails."""
import json, math, os, sys


def dist(a, b):
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))


def ground_fit(a, b):
    """Residual of the best yaw + ground translation taking pose a onto pose b, and the two."""
    ca = [sum(p[i] for p in a) / len(a) for i in (0, 2)]
    cb = [sum(p[i] for p in b) / len(b) for i in (0, 2)]
    sxx = sxy = 0.0
    for p, q in zip(a, b):
        ax, az, bx, bz = p[0] - ca[0], p[2] - ca[1], q[0] - cb[0], q[2] - cb[1]
        sxx += ax * bx + az * bz
        sxy += ax * bz - az * bx
    th = math.atan2(sxy, sxx)
    c, s = math.cos(th), math.sin(th)
    res = 0.0
    for p, q in zip(a, b):
        ax, az = p[0] - ca[0], p[2] - ca[1]
        res = max(res, dist([c * ax - s * az + cb[0], p[1], s * ax + c * az + cb[1]], q))
    return res, math.degrees(th), dist(ca, cb)


failed = []


def check(ok, what):
    print(("  ok    " if ok else "  FAIL  ") + what)
    if not ok:
        failed.append(what)


args = sys.argv[1:]
required = set()
if args and args[0] == "--require":
    required = set(args[1].split(","))
    args = args[2:]
for path in args:
    ours = json.load(open(path + ".ours.json"))
    frames = ours["frames"]
    n = len(frames)
    height = max(p[1] for p in frames[0]) - min(p[1] for p in frames[0])
    in_place = "inplace" in os.path.basename(path)
    print(f"{path}: '{ours['animation']}', {n} keys at {ours['fps']:.4f} fps")
    moving = [j for j in range(len(frames[0])) if any(dist(frames[0][j], f[j]) > 1e-6 * height for f in frames)]
    res, yaw, travel = ground_fit([frames[0][j] for j in moving], [frames[-1][j] for j in moving])
    check(res < 1e-4 * height, f"closing key = first pose moved by yaw {yaw:.1f} deg, travel {travel / height:.3f} heights (residual {res / height:.1e})")
    if in_place:
        check(travel < 1e-5 * height and abs(yaw) < 1e-3, "in place: no travel or turn per loop")
    base = os.path.basename(path)
    engines = [("cyclify", frames)] + [(e, json.load(open(f"{path}.{e}.json"))["frames"]) for e in ("blender", "three") if os.path.exists(f"{path}.{e}.json")]
    hips = next((j for j, name in enumerate(ours["names"]) if name.lower() == "hips"), None)
    if hips is not None and (in_place or "motion" in base):
        # In place and root motion start at the origin (the hips' ground position on the first key).
        for engine, fr in engines:
            h0 = fr[0][hips]
            check(math.hypot(h0[0], h0[2]) < 1e-4 * height, f"{engine}: starts at the origin (hips on the ground at ({h0[0]:.5f}, {h0[2]:.5f}))")
    if "face" in base:
        # Turned to face +Z: the hips' heading (the thighs' axis turned a quarter about up),
        # averaged over the loop (in place, the turn is gone and the sway averages out).
        left, right = (ours["names"].index(n) if n in ours["names"] else None for n in ("LeftUpLeg", "RightUpLeg"))
        check(left is not None and right is not None, "face: the thighs LeftUpLeg and RightUpLeg found")
        if left is not None and right is not None:
            for engine, fr in engines:
                c = s_ = 0.0
                for f in fr[:-1]:
                    lx, lz = f[left][0] - f[right][0], f[left][2] - f[right][2]
                    # facing = lateral x up (+Y) = (-lz, 0, lx)
                    fx, fz = -lz, lx
                    a = math.atan2(fx, fz)
                    c += math.cos(a)
                    s_ += math.sin(a)
                mean = math.degrees(math.atan2(s_, c))
                check(abs(mean) < 3.0, f"{engine}: faces +Z (mean heading {mean:.2f} deg from +Z)")
    for engine in sorted(required):
        check(os.path.exists(f"{path}.{engine}.json"), f"{engine}: read the file (wrote {os.path.basename(path)}.{engine}.json)")
    if os.path.exists(path + ".blender.json"):
        bl = json.load(open(path + ".blender.json"))
        check(set(ours["names"]) <= set(bl["bones"]), "Blender: every joint is a bone of the same name")
        check(abs((bl["frame_range"][1] - bl["frame_range"][0]) - (n - 1)) < 1e-2, f"Blender: action spans {bl['frame_range']} = {n - 1} frames")
        worst = max(dist(a, b) for fo, fb in zip(frames, bl["frames"]) for a, b in zip(fo, fb) if b is not None)
        check(worst < 1e-4 * height, f"Blender: bone heads within {worst / height:.1e} of height on every key")
    if os.path.exists(path + ".three.json"):
        th = json.load(open(path + ".three.json"))
        check(all(p is not None for p in th["frames"][0]), "three.js: every joint node found by its (sanitised) name")
        check(abs(th["duration"] - (n - 1) / ours["fps"]) < 1e-5, f"three.js: clip lasts {th['duration']:.6f} s = (keys - 1) / fps")
        # The last key is the next play's time 0 for a player that wraps, so it is left out.
        worst = max(dist(a, b) for fo, ft in zip(frames[:-1], th["frames"][:-1]) for a, b in zip(fo, ft))
        check(worst < 1e-4 * height, f"three.js: joints within {worst / height:.1e} of height on every key")
        steps = sorted(max(dist(a, b) for a, b in zip(frames[k], frames[k + 1])) for k in range(n - 1))
        jump = max(dist(a, b) for a, b in zip(*th["wrap"]))
        if in_place:
            check(jump < 0.1 * steps[len(steps) // 2], f"three.js: wrapping by time moves joints {jump / steps[len(steps) // 2]:.3f} frame steps (no pop)")
        else:
            print(f"  info  three.js: wrapping by time returns the root by the loop delta ({jump / height:.3f} heights): root motion is the engine's")

print(f"{len(failed)} checks failed" if failed else "all checks passed")
sys.exit(1 if failed else 0)
