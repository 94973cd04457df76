"""Joint world positions and heading axes of a written loop, read with nothing of cyclify's:
the plain-Python glTF reader of scripts/fixtures/readers.py (node-tree forward kinematics)
and the BVH reader of scripts/check_streams.py (channels in file order, position channels
replacing the offset).

    python3 tests/support/root_forms.py FILE.glb|FILE.gltf|FILE.bvh JOINT...

Prints JSON: {"fps": ..., "names": [JOINT...], "positions": [[[x, y, z] per joint] per frame
(glTF: per key of the file's last animation)], "axes": {JOINT: [[x, y, z] per frame]}}, the axes
being each joint's local +X and +Z turned into the world ("x" and "z" entries), so that a test
can read a joint's heading. A joint missing from the file is an error.
"""

import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "scripts", "fixtures"))
sys.path.insert(0, os.path.join(HERE, "..", "..", "scripts"))

import check_streams  # noqa: E402
import readers  # noqa: E402


def gltf(path, names):
    g = readers.Gltf(path)
    nodes = g.json["nodes"]
    index = {}
    for i, n in enumerate(nodes):
        index.setdefault(n.get("name"), i)
    missing = [n for n in names if n not in index]
    if missing:
        raise SystemExit(f"{path}: no node named {missing}")
    anim = len(g.json["animations"]) - 1
    chans = g.channels(anim)
    times = next(iter(next(iter(chans.values())).values()))[0]
    positions, axes = [], {n: {"x": [], "z": []} for n in names}
    for k in range(len(times)):
        world = g.world_at_key(anim, k)
        positions.append([readers.origin(world[index[n]]) for n in names])
        for n in names:
            m = world[index[n]]
            axes[n]["x"].append([m[r][0] for r in range(3)])
            axes[n]["z"].append([m[r][2] for r in range(3)])
    fps = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 else 0.0
    return {"fps": fps, "names": names, "positions": positions, "axes": axes}


def bvh(path, names):
    joints, rows, dt = check_streams.read_bvh(path)
    have = {j["name"] for j in joints}
    missing = [n for n in names if n not in have]
    if missing:
        raise SystemExit(f"{path}: no joint named {missing}")
    positions, axes = [], {n: {"x": [], "z": []} for n in names}
    for row in rows:
        world_r, world_p, k = [None] * len(joints), [None] * len(joints), 0
        for j, joint in enumerate(joints):
            local_p = list(joint.get("offset", [0.0, 0.0, 0.0]))
            local_r = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
            for ch in joint["channels"]:
                v = row[k]
                k += 1
                if ch.endswith("position"):
                    local_p["XYZ".index(ch[0])] = v
                else:
                    local_r = check_streams.mat_mul(local_r, check_streams.axis_rotation(ch[0], v))
            p = joint["parent"]
            if p is None:
                world_r[j], world_p[j] = local_r, local_p
            else:
                pr, pp = world_r[p], world_p[p]
                world_p[j] = [pp[r] + sum(pr[r][c] * local_p[c] for c in range(3)) for r in range(3)]
                world_r[j] = check_streams.mat_mul(pr, local_r)
        by_name = {joint["name"]: j for j, joint in enumerate(joints) if joint["name"]}
        positions.append([world_p[by_name[n]] for n in names])
        for n in names:
            m = world_r[by_name[n]]
            axes[n]["x"].append([m[r][0] for r in range(3)])
            axes[n]["z"].append([m[r][2] for r in range(3)])
    return {"fps": 1.0 / dt, "names": names, "positions": positions, "axes": axes}


def main():
    path, names = sys.argv[1], sys.argv[2:]
    out = bvh(path, names) if path.lower().endswith(".bvh") else gltf(path, names)
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
