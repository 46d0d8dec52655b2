"""How often an AntMaze run's ant lay on its back, from its replay shards.

For every `STRIDE`-th shard of each RUN: the share of stored steps whose torso up-axis points
down (z-component 1 − 2(qx² + qy²) < 0, from the quaternion at obs[3:7]), the share of episodes
that end so, and the mean net displacement of the achieved goal over an episode.

    .venv/bin/python scripts/ant-flips.py RUN... [--stride N]
"""
import argparse
import glob
import os

import numpy as np
import pyarrow.parquet as pq


def shard_stats(path):
    t = pq.read_table(path, columns=["episode", "t", "obs", "achieved_goal", "next_achieved_goal"])
    dim = len(t["obs"][0])
    obs = np.asarray(t["obs"].combine_chunks().values).reshape(-1, dim)
    up = 1.0 - 2.0 * (obs[:, 4] ** 2 + obs[:, 5] ** 2)
    episode, step = np.asarray(t["episode"]), np.asarray(t["t"])
    ag = np.asarray(t["achieved_goal"].combine_chunks().values).reshape(-1, 2)
    nag = np.asarray(t["next_achieved_goal"].combine_chunks().values).reshape(-1, 2)
    ends, disp = [], []
    for e in np.unique(episode):
        rows = np.flatnonzero(episode == e)
        first, last = rows[np.argmin(step[rows])], rows[np.argmax(step[rows])]
        ends.append(up[last] < 0.0)
        disp.append(np.linalg.norm(nag[last] - ag[first]))
    return episode.min(), episode.max(), (up < 0.0).mean(), np.mean(ends), np.mean(disp)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+")
    p.add_argument("--stride", type=int, default=7, help="every N-th shard, and the last")
    a = p.parse_args()
    for run in a.runs:
        shards = sorted(glob.glob(os.path.join(run, "replay", "part-*.parquet")))
        if not shards:
            raise SystemExit(f"ant-flips: {run} has no replay shards")
        print(f"{run}\n  episodes   on its back (steps)   ends on its back   net displacement")
        for path in sorted(set(shards[:: a.stride] + shards[-1:])):
            lo, hi, steps, ends, disp = shard_stats(path)
            print(f"  {lo:>5}-{hi:<5} {steps:>12.0%} {ends:>19.0%} {disp:>18.2f}")


if __name__ == "__main__":
    main()
