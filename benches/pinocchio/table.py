#!/usr/bin/env python3
"""Markdown table of bench.cpp results.

    python benches/pinocchio/table.py RESULT.json [RESULT.json ...]

Each file holds the JSON line printed by bench.cpp (run.sh saves it as
build/result_<robot>.json).  When several files are for the same robot (repeated
runs), the table shows, per algorithm, the lowest of their medians: on a shared
machine the least disturbed run is the best estimate of the undisturbed time.
"""

import json
import sys

ALGOS = ["fk", "rnea", "crba", "nle", "gravity", "coriolis", "aba", "frame_jacobian", "jacobian_dot"]


def main(paths):
    by_robot = {}
    for p in paths:
        with open(p) as f:
            r = json.loads(f.read().strip().splitlines()[-1])
        by_robot.setdefault(r["robot"], []).append(r)
    robots = list(by_robot)
    head = "| algorithm | " + " | ".join(
        f"{r} (nv={by_robot[r][0]['nv']}, {by_robot[r][0]['link']})" for r in robots) + " |"
    print(head)
    print("|---|" + "---:|" * len(robots))
    for a in ALGOS:
        cells = []
        for r in robots:
            vals = [x["ns_per_call"][a] for x in by_robot[r]]
            cells.append(f"{min(vals):.0f}")
        print(f"| `{a}` | " + " | ".join(cells) + " |")
    runs = {r: len(v) for r, v in by_robot.items()}
    print(f"\nns per call; runs per robot: {runs}")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        print(__doc__)
        sys.exit(2)
    main(sys.argv[1:])
