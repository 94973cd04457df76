"""Checks the per-frame CSV printouts of a loop played N times in an engine (Godot 3, three.js,
Blender: scripts/engines/godot/play.gd, three_play.mjs, blender_play.py).

    python3 check_repeats.py FILE.glb ENGINE.csv MODE [HIPS [ROOT]]

MODE says what the engine did with the root:
- wrap: plain repetition (the engine wraps every track by time). For an in-place loop the hips
  must come back to the same place every loop (repetition m at step k equals repetition 0 at
  step k); for a travelling loop they jump back by the loop delta (printed, not checked).
- carry: the engine carries the motion on (Godot's AnimationTree root motion, three.js with the
  root track accumulated, Blender's Cycles "repeat with offset"): repetition m at step k must be
  repetition 0 at step k moved by m loop deltas, a loop delta being a turn about the vertical
  and a move on the ground (fitted to the hips' path from repetition 0 to repetition 1), and
  that delta must be the one cyclify wrote (FILE.ours.json, its first key to its last: the hips'
  move and the turn of the whole pose).
- carry-translation: as carry, for an engine that carries the travel but not the turn
  (Blender's Cycles modifier offsets each curve by its own change, so a location curve walks on
  while rotations repeat): the loop delta is a move on the ground only, and must be the hips'
  move cyclify wrote; the turn the engine drops is printed.
Both modes print the hips' ground distance from the origin at the first frame and the seam's
second difference over the median second difference (a kink at the wrap shows above ~3).
Exits non-zero when a check fails.
"""

import csv
import json
import math
import sys


def load(path):
    rows, info = [], ""
    inside = False
    for line in open(path):
        line = line.strip()
        if line.startswith("INFO"):
            info = line
        if line == "BEGIN CSV":
            inside = True
            continue
        if line == "END CSV":
            break
        if inside:
            rows.append(line)
    if not rows:
        raise SystemExit(f"{path}: no CSV between BEGIN CSV and END CSV: the engine did not run")
    r = list(csv.reader(rows))
    head, body = r[0], [[float(v) for v in x] for x in r[1:]]
    return head, body, info


def col(head, body, name):
    lname = name.lower()
    idx = [i for i, h in enumerate(head) if h.lower() in (lname + "_x", lname + "_y", lname + "_z")]
    if len(idx) != 3:
        raise SystemExit(f"no columns for {name} in {head}")
    return [[row[i] for i in idx] for row in body]


def fit(a, b):
    """Turn about +Y (radians, counter-clockwise seen from above in x, z) and ground translation
    taking the points a onto b, least squares on the ground plane."""
    ca = [sum(p[0] for p in a) / len(a), sum(p[2] for p in a) / len(a)]
    cb = [sum(p[0] for p in b) / len(b), sum(p[2] for p in b) / len(b)]
    sxx = sxy = 0.0
    for p, q in zip(a, b):
        ax, az, bx, bz = p[0] - ca[0], p[2] - ca[1], q[0] - cb[0], q[2] - cb[1]
        sxx += ax * bx + az * bz
        sxy += az * bx - ax * bz
    th = math.atan2(sxy, sxx)
    c, s = math.cos(th), math.sin(th)
    # b = R a + t with R a rotation about +Y: x' = c x + s z, z' = -s x + c z
    t = [cb[0] - (c * ca[0] + s * ca[1]), cb[1] - (-s * ca[0] + c * ca[1])]
    return th, t


def apply(th, t, p):
    c, s = math.cos(th), math.sin(th)
    return [c * p[0] + s * p[2] + t[0], p[1], -s * p[0] + c * p[2] + t[1]]


def ground_yaw(a, b):
    """Turn (degrees) of the best ground fit taking pose a onto pose b (every joint)."""
    return math.degrees(fit(a, b)[0])


def main():
    glb, path, mode = sys.argv[1:4]
    hips_name = sys.argv[4] if len(sys.argv) > 4 else "Hips"
    ours = json.load(open(glb + ".ours.json"))
    names = ours["names"]
    frames = ours["frames"]
    height = max(p[1] for p in frames[0]) - min(p[1] for p in frames[0])
    n_keys = len(frames)
    per_loop = n_keys - 1  # steps per repetition: the last key is the next repetition's first
    head, body, info = load(path)
    hips = col(head, body, hips_name)
    loops = (len(hips) - 1) // per_loop
    j = next(i for i, n in enumerate(names) if n.lower() == hips_name.lower())
    d_ours = [frames[-1][j][0] - frames[0][j][0], frames[-1][j][2] - frames[0][j][2]]
    yaw_ours = ground_yaw(frames[0], frames[-1])
    failed = []

    def check(ok, what):
        print(("  ok    " if ok else "  FAIL  ") + what)
        if not ok:
            failed.append(what)

    print(f"{path}: {info}")
    print(f"  {loops} repetitions of {per_loop} steps; hips ground position at the first frame "
          f"({hips[0][0]:.4f}, {hips[0][2]:.4f}), {math.hypot(hips[0][0], hips[0][2]) / height:.3f} heights from the origin")
    tol = 1e-3 * height
    worst = 0.0
    if mode in ("carry", "carry-translation"):
        rep0 = hips[:per_loop + 1]
        rep1 = hips[per_loop:2 * per_loop + 1]
        if mode == "carry":
            th, t = fit(rep0, rep1)
        else:
            th = 0.0
            t = [sum(b[0] - a[0] for a, b in zip(rep0, rep1)) / len(rep0), sum(b[2] - a[2] for a, b in zip(rep0, rep1)) / len(rep0)]
        for m in range(1, loops):
            for k in range(per_loop + 1):
                want = list(hips[k])
                for _ in range(m):
                    want = apply(th, t, want)
                worst = max(worst, max(abs(x - y) for x, y in zip(hips[k + m * per_loop], want)))
        moved = [apply(th, t, hips[0])[0] - hips[0][0], apply(th, t, hips[0])[2] - hips[0][2]]
        turn_ok = abs(math.degrees(th) - yaw_ours) < 0.05 if mode == "carry" else True
        if mode == "carry-translation" and abs(yaw_ours) >= 0.05:
            print(f"  info  the engine carries no turn: each repetition starts at the first heading, not {yaw_ours:.3f} deg on")
        check(math.hypot(moved[0] - d_ours[0], moved[1] - d_ours[1]) < tol and turn_ok,
              f"loop delta in the engine: hips move ({moved[0]:.4f}, {moved[1]:.4f}), turn {math.degrees(th):.3f} deg; "
              f"written: ({d_ours[0]:.4f}, {d_ours[1]:.4f}), {yaw_ours:.3f} deg")
        check(worst < tol, f"repetition m = repetition 0 moved by m loop deltas (worst {worst / height:.1e} heights)")
    else:
        for m in range(1, loops):
            for k in range(per_loop + 1):
                worst = max(worst, max(abs(x - y) for x, y in zip(hips[k + m * per_loop], hips[k])))
        travel = math.hypot(*d_ours) / height
        if travel < 1e-5:
            check(worst < tol, f"in place: every repetition in the same place (worst {worst / height:.1e} heights)")
        else:
            print(f"  info  travelling loop played by plain wrap: the hips jump back {travel:.3f} heights per loop")
    # Seam smoothness: second difference of the hips at each wrap over the median.
    acc = []
    for k in range(1, len(hips) - 1):
        acc.append(math.sqrt(sum((hips[k + 1][i] - 2 * hips[k][i] + hips[k - 1][i]) ** 2 for i in range(3))))
    med = sorted(acc)[len(acc) // 2]
    seams = [acc[m * per_loop - 1] / med for m in range(1, loops) if m * per_loop - 1 < len(acc)]
    seam_idx = {m * per_loop - 1 + d for m in range(1, loops + 1) for d in (-1, 0, 1)}
    inside = max((a for i, a in enumerate(acc) if i not in seam_idx), default=0.0) / med
    if seams:
        print(f"  info  hips second difference at the seams: {', '.join(f'{s:.1f}' for s in seams)} x the median "
              f"(at most {inside:.1f} x elsewhere)")
    print(f"  {len(failed)} checks failed" if failed else "  all checks passed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
