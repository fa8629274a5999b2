#!/usr/bin/env python3
"""The single-writer limit of `mpirun pucker enumerate|candidates` (docs/scale-out.md), simulated
from a measured distribution of task costs.

Model: P workers take the runs in run order, each the next run when it is free, but run i only
once run i - W is committed (W = 16 P + 16, the window of src/distributed/dist.c). The writer
commits in run order, t_w seconds per record (receive, rebuild the model, append, fsync):
    commit_i = max(finish_i, commit_{i-1}) + t_w.
Efficiency = (sum of task costs) / (P * makespan). Message latency and the writer's dispatch work
are left out (both are small against t_w).

    writer_model.py COSTS.csv T_W N_TASKS [P ...]
COSTS.csv: `pucker catalog export CATALOG --records` (its `seconds` column). T_W in seconds.
N_TASKS: runs of the campaign (e.g. 28584: the 14,292 patterns with <= 16 impurities per cell
of the triangular (4,4) array, two methods each). The column t_w = 0 is the same campaign with
a writer that costs nothing: what is lost there is the tail (the last long runs), not the
writer.
"""
import csv
import heapq
import random
import sys


def simulate(costs, p, t_w, n_tasks, seed=1):
    rng = random.Random(seed)
    w = 16 * p + 16
    free = [0.0] * p  # heap of the workers' free times
    commit = [0.0] * n_tasks
    total = 0.0
    for i in range(n_tasks):
        c = rng.choice(costs)
        total += c
        f = heapq.heappop(free)
        start = max(f, commit[i - w]) if i >= w else f
        finish = start + c
        heapq.heappush(free, finish)
        commit[i] = max(finish, commit[i - 1] if i else 0.0) + t_w
    return total / (p * commit[-1])


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    with open(sys.argv[1]) as f:
        costs = [float(r["seconds"]) for r in csv.DictReader(f)]
    t_w = float(sys.argv[2])
    n = int(sys.argv[3])
    ps = [int(a) for a in sys.argv[4:]] or [1, 2, 8, 64, 1024, 16384]
    mean = sum(costs) / len(costs)
    print(f"{len(costs)} task costs: mean {mean:.4f} s, max {max(costs):.3f} s; "
          f"t_w {1e3 * t_w:.3f} ms; writer saturates at P* = mean / t_w = {mean / t_w:.0f}")
    print(f"{n} runs; efficiency of P workers (simulated), with t_w = 0, and the bound min(1, P*/P)")
    print("workers  efficiency  (t_w = 0)  min(1, P*/P)")
    for p in ps:
        e = simulate(costs, p, t_w, n)
        e0 = simulate(costs, p, 0.0, n)
        print(f"{p:7d}  {e:10.3f}  {e0:9.3f}  {min(1.0, mean / t_w / p):12.3f}")


if __name__ == "__main__":
    main()
