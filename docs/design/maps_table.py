"""Pass 4's table (docs/design.md): per map candidate, the worst and mean cell of the best
configuration's mean backward error over the design seeds, its least-squares reference's
mean, and the mean time a design run spent training, from `g2p design maps`' JSON lines.

    python docs/design/maps_table.py docs/design_maps.jsonl
"""

from __future__ import annotations

import collections
import json
import statistics
import sys


def table(path: str) -> list[str]:
    rows = [json.loads(line) for line in open(path)]
    by: dict[str, list[dict]] = collections.defaultdict(list)
    for r in rows:
        by[r["candidate"]].append(r)
    out = ["| candidate | worst cell (deg) | mean cell | lsq mean | training per run (s) |",
           "| --- | --- | --- | --- | --- |"]
    for name, runs in sorted(by.items()):
        cells: dict[tuple, list[float]] = collections.defaultdict(list)
        lsq: dict[tuple, list[float]] = collections.defaultdict(list)
        for r in runs:
            for case, v in r["g2p_deg"].items():
                cells[(r["task"], case)].append(v)
            for case, v in r["lsq_deg"].items():
                lsq[(r["task"], case)].append(v)
        means = [statistics.mean(v) for v in cells.values()]
        lsq_mean = statistics.mean(statistics.mean(v) for v in lsq.values())
        train = statistics.mean(r["train_s"] for r in runs)
        out.append(f"| {name} | {max(means):.2f} | {statistics.mean(means):.2f} | "
                   f"{lsq_mean:.2f} | {train:.1f} |")
    return out


if __name__ == "__main__":
    print("\n".join(table(sys.argv[1])))
