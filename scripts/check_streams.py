#!/usr/bin/env python3
"""Reads back the streams `cyclify loop --repeat 3` writes and measures them with nothing of
cyclify's own code: its own BVH parser and forward kinematics (plain Python, no third-party
modules), joint positions relative to the hips, and the heading of the hip axis.

For each clip it reports:
  pop    the largest frame-to-frame change of the stream (root mean square over the joints of
         their positions relative to the hips) over the 99th percentile of the same in the
         original take: a visible pop is above 1.6;
  turns  the heading change of the hip axis over each of the three repetitions, against the
         raw cut's (the cycle `loop` printed, measured on the original take).

Usage: scripts/check_streams.py [--cyclify target/release/cyclify] CLIP_OR_FOLDER...
"""

import math
import os
import re
import subprocess
import sys
import tempfile


def read_bvh(path):
    """Joints (name, parent index, offset, channels) and frames (lists of floats)."""
    tokens = open(path, encoding="utf-8-sig", errors="replace").read().split()
    joints, stack, i = [], [], 0
    while tokens[i] != "MOTION":
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            joints.append({"name": tokens[i + 1], "parent": stack[-1] if stack else None, "channels": []})
            i += 2
        elif t == "End":
            joints.append({"name": None, "parent": stack[-1], "channels": []})
            i += 2
        elif t == "{":
            stack.append(len(joints) - 1)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            joints[stack[-1]]["offset"] = [float(v) for v in tokens[i + 1:i + 4]]
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            joints[stack[-1]]["channels"] = tokens[i + 2:i + 2 + n]
            i += 2 + n
        else:
            i += 1
    frames = int(tokens[i + 2])
    dt = float(tokens[i + 5])
    values = [float(v) for v in tokens[i + 6:]]
    width = sum(len(j["channels"]) for j in joints)
    rows = [values[f * width:(f + 1) * width] for f in range(frames)]
    return joints, rows, dt


def mat_mul(a, b):
    return [[sum(a[r][k] * b[k][c] for k in range(3)) for c in range(3)] for r in range(3)]


def axis_rotation(axis, degrees):
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    if axis == "X":
        return [[1, 0, 0], [0, c, -s], [0, s, c]]
    if axis == "Y":
        return [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def positions(joints, row):
    """World positions of the named joints of one frame (BVH: channels in file order, the
    rotations composed in their own order, a position channel replacing the offset)."""
    world_r, world_p, out, k = [None] * len(joints), [None] * len(joints), {}, 0
    for j, joint in enumerate(joints):
        local_p = list(joint.get("offset", [0.0, 0.0, 0.0]))
        local_r = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        for ch in joint["channels"]:
            v = row[k]
            k += 1
            if ch.endswith("position"):
                local_p["XYZ".index(ch[0])] = v
            else:
                local_r = mat_mul(local_r, axis_rotation(ch[0], v))
        p = joint["parent"]
        if p is None:
            world_r[j], world_p[j] = local_r, local_p
        else:
            pr, pp = world_r[p], world_p[p]
            world_p[j] = [pp[r] + sum(pr[r][c] * local_p[c] for c in range(3)) for r in range(3)]
            world_r[j] = mat_mul(pr, local_r)
        if joint["name"] is not None:
            out[joint["name"]] = world_p[j]
    return out


def base(name):
    return name.split(":")[-1].lower().replace("_", "")


LEFT_HIPS = ["leftupleg", "lefthip", "upperlegl", "lthigh", "lfemur", "leftthigh", "lhipjoint"]
RIGHT_HIPS = ["rightupleg", "righthip", "upperlegr", "rthigh", "rfemur", "rightthigh", "rhipjoint"]


def find_joints(joints):
    """The hips (the joint the others are measured from) and the two thighs (the hip axis)."""
    names = [j["name"] for j in joints if j["name"]]
    by_base = {base(n): n for n in names}
    hips = next((by_base[b] for b in ("hips", "hip", "pelvis", "root") if b in by_base), names[0])
    left = next((by_base[b] for b in LEFT_HIPS if b in by_base), None)
    right = next((by_base[b] for b in RIGHT_HIPS if b in by_base), None)
    return hips, left, right


def percentile(values, p):
    v = sorted(values)
    pos = p * (len(v) - 1)
    lo = int(math.floor(pos))
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (pos - lo)


def relative_steps(frames, names, hips):
    out = []
    for a, b in zip(frames, frames[1:]):
        total = 0.0
        for n in names:
            da = [a[n][i] - a[hips][i] for i in range(3)]
            db = [b[n][i] - b[hips][i] for i in range(3)]
            total += sum((db[i] - da[i]) ** 2 for i in range(3))
        out.append(math.sqrt(total / len(names)))
    return out


def heading(frame, left, right):
    # Y is up in every shared clip; the facing is perpendicular to the hip axis.
    axis = [frame[left][i] - frame[right][i] for i in range(3)]
    return math.atan2(axis[0], axis[2])


def wrap(deg):
    return (deg + 180.0) % 360.0 - 180.0


def check(clip, cyclify):
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "stream.bvh")
        run = subprocess.run([cyclify, "loop", clip, "-o", out, "--repeat", "3"], capture_output=True, text=True)
        if run.returncode != 0:
            return None, run.stderr.strip().splitlines()[-1]
        cycle = re.search(r"cycle ([0-9.]+)\.\.([0-9.]+) s", run.stdout)
        result = re.search(r"result: (\w+) \(frames (\d+)\)", run.stdout)
        joints, rows, dt = read_bvh(clip)
        s_joints, s_rows, _ = read_bvh(out)
    hips, left, right = find_joints(joints)
    names = [j["name"] for j in joints if j["name"]]
    body = [n for n in names if n != hips]
    take = [positions(joints, r) for r in rows]
    stream = [positions(s_joints, r) for r in s_rows]
    p99 = percentile(relative_steps(take, body, hips), 0.99)
    pop = max(relative_steps(stream, body, hips)) / max(p99, 1e-12)
    n = int(result.group(2))
    a, b = float(cycle.group(1)), float(cycle.group(2))
    # The cycle times refer to the clip as cyclify read it; a clip taken as a loop (played
    # twice) has its cycle beyond the clip's end: measured on the clip played on.
    fa = min(int(round(a / dt)), len(take) - 1)
    fb = int(round(b / dt))
    raw_turn = None
    if fb < len(take) and left and right:
        raw_turn = math.degrees(sum(
            math.radians(wrap(math.degrees(heading(take[f + 1], left, right) - heading(take[f], left, right))))
            for f in range(fa, fb)))
    turns = []
    if left and right:
        for k in range(2):
            turns.append(sum(
                wrap(math.degrees(heading(stream[f + 1], left, right) - heading(stream[f], left, right)))
                for f in range(k * n, (k + 1) * n)))
    return {"method": result.group(1), "pop": pop, "turns": turns, "raw_turn": raw_turn}, None


def main():
    args = sys.argv[1:]
    cyclify = "target/release/cyclify"
    if args[:1] == ["--cyclify"]:
        cyclify, args = args[1], args[2:]
    clips = []
    for a in args:
        if os.path.isdir(a):
            for root, _, files in os.walk(a):
                clips += [os.path.join(root, f) for f in files if f.lower().endswith(".bvh")]
        else:
            clips.append(a)
    worst_pop, bad = 0.0, 0
    print("clip | method | stream pop | turns per loop | raw turn | ok")
    for clip in sorted(clips):
        r, err = check(clip, cyclify)
        if r is None:
            print(f"{clip} | error: {err}")
            bad += 1
            continue
        turn_ok = r["raw_turn"] is None or all(abs(wrap(t - r["raw_turn"])) <= 25.0 for t in r["turns"])
        ok = r["pop"] <= 1.6 and turn_ok
        bad += not ok
        worst_pop = max(worst_pop, r["pop"])
        raw = "-" if r["raw_turn"] is None else f"{wrap(r['raw_turn']):.1f}"
        turns = ", ".join(f"{wrap(t):.1f}" for t in r["turns"])
        print(f"{clip} | {r['method']} | {r['pop']:.2f} | {turns} | {raw} | {'yes' if ok else 'NO'}")
    print(f"{len(clips) - bad} of {len(clips)} streams without a pop or an added turn; largest pop {worst_pop:.2f}")


if __name__ == "__main__":
    main()
