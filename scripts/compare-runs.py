"""Compare the result tables of two run trees (e.g. the local and the Slurm engine's smoke runs).

    python scripts/compare-runs.py RUNS_A RUNS_B

Every Parquet table under A must exist under B with equal contents, and no table of B may be
missing from A; `ablate --shard` files (`NAME-i-of-n.parquet`, the Slurm engine's pieces of
a sweep, merged into NAME.parquet) are not compared. Wall-clock fields, which legitimately differ between two executions, are left
out: the `wall_s` column and the `*_ms` timing metrics of metrics.parquet (in the run folder and
in its checkpoints). Exit 0 when equal, 1 listing the differences, 2 on bad arguments.
"""
import pathlib
import re
import sys

import pyarrow.compute as pc
import pyarrow.parquet as pq


def comparable(path):
    table = pq.read_table(path)
    if path.name == "metrics.parquet":
        table = table.filter(pc.invert(pc.ends_with(table["metric"], "_ms"))).drop_columns(["wall_s"])
    return table


def tables(root):
    return {
        p.relative_to(root)
        for p in root.rglob("*.parquet")
        if ".slurm" not in p.parts and not re.fullmatch(r".+-\d+-of-\d+\.parquet", p.name)
    }


def main(argv):
    if len(argv) != 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    a, b = pathlib.Path(argv[1]), pathlib.Path(argv[2])
    for root in (a, b):
        if not root.is_dir():
            print(f"compare-runs: no folder {root}", file=sys.stderr)
            return 2
    left, right = tables(a), tables(b)
    problems = [f"only in {a}: {p}" for p in sorted(left - right)]
    problems += [f"only in {b}: {p}" for p in sorted(right - left)]
    for rel in sorted(left & right):
        if not comparable(a / rel).equals(comparable(b / rel)):
            problems.append(f"differs: {rel}")
    for line in problems:
        print(line)
    print(f"compare-runs: {len(left & right)} tables in both, {len(problems)} difference(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
