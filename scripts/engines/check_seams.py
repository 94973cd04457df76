"""Compares the seams of in-place loops with those of the same loops' root motion carried on by
an engine, from the per-frame CSV printouts of engines/godot/play.gd and three_play.mjs.

    python3 check_seams.py IN_PLACE.csv:MOTION.csv [...] [--hips NAME]

For each pair: the hips' second difference at each wrap over its median second difference
(as engines/check_repeats.py prints it), largest over the wraps, in place and with root motion.
In place, an engine wraps the loop by time and the hips come back to where they started;
with root motion, the engine carries the root on and the hips travel as captured. The in-place
seam must be as smooth as the travelling one: at most 1.25 times its ratio plus 0.25. Exits
non-zero when a pair fails.
"""

import math
import sys

from check_repeats import col, load


def ratio(path, hips, loops=None):
    head, body, info = load(path)
    track = col(head, body, hips)
    fields = dict(kv.split("=", 1) for kv in info.split()[1:] if "=" in kv)
    n_loops = int(fields.get("loops", loops or 3))
    per_loop = (len(track) - 1) // n_loops
    acc = [math.sqrt(sum((track[k + 1][i] - 2 * track[k][i] + track[k - 1][i]) ** 2 for i in range(3)))
           for k in range(1, len(track) - 1)]
    median = sorted(acc)[len(acc) // 2]
    seams = [acc[m * per_loop - 1] / median for m in range(1, n_loops) if m * per_loop - 1 < len(acc)]
    return max(seams) if seams else 0.0


def main():
    args = sys.argv[1:]
    hips = "Hips"
    if "--hips" in args:
        i = args.index("--hips")
        hips = args[i + 1]
        del args[i:i + 2]
    failed = 0
    for pair in args:
        in_place, motion = pair.split(":")
        a, b = ratio(in_place, hips), ratio(motion, hips)
        ok = a <= 1.25 * b + 0.25
        print(f"  {'ok  ' if ok else 'FAIL'}  hips second difference at the seams over the median: in place {a:.2f} "
              f"({in_place}), root motion carried on {b:.2f} ({motion})")
        failed += not ok
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
