"""Compares the skinned mesh vertices cyclify computes (NAME.ours.json) with Blender's
armature-deformed meshes (NAME.blender.json) on the same frames, as point sets (the two
importers split vertices differently): the largest distance from a vertex of either set to
the nearest vertex of the other, as a fraction of the body's height. Exits non-zero when a
file's distance is over 1e-3 of height."""
import json, math, os, sys

out, names = sys.argv[1], sys.argv[2:]
failed = []


def nearest(p, pts, grid, cell):
    best = math.inf
    key = tuple(int(math.floor(c / cell)) for c in p)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                for q in grid.get((key[0] + dx, key[1] + dy, key[2] + dz), ()):
                    best = min(best, math.dist(p, q))
    if best == math.inf:
        best = min(math.dist(p, q) for q in pts)
    return best


def one_way(a, b, cell):
    grid = {}
    for q in b:
        grid.setdefault(tuple(int(math.floor(c / cell)) for c in q), []).append(q)
    return max(nearest(p, b, grid, cell) for p in a)


for name in names:
    ours = json.load(open(os.path.join(out, name + ".ours.json")))
    bl = json.load(open(os.path.join(out, name + ".blender.json")))
    ys = [p[1] for p in ours["joints"][0]]
    height = max(ys) - min(ys)
    worst = 0.0
    for k, a, b in zip(ours["frames"], ours["vertices"], bl["frames"]):
        d = max(one_way(a, b, 0.05 * height), one_way(b, a, 0.05 * height))
        worst = max(worst, d)
        print(f"  {name} frame {k}: {len(a)} vertices (Blender {len(b)}), farthest {d / height:.1e} of height")
    ok = worst < 1e-3 * height
    print(("ok    " if ok else "FAIL  ") + f"{name}: skinned vertices within {worst / height:.1e} of height of Blender's on every frame checked")
    if not ok:
        failed.append(name)
sys.exit(1 if failed else 0)
