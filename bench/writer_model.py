#!/usr/bin/env python3
"""The single-writer limit of `mpirun pucker enumerate|candidates` (docs/scale-out.md), simulated
from a measured distribution of task costs.

Model: P workers take the runs in run order, each the next run when it is free, but run i only
once run i - W is committed (W = A P + B, the window of src/distributed/dist.c; --window A,B,
default the window dist.c uses, 64 P + 256 capped below by 16 P + 16 and above by
max(16 P + 16, 8192)). The writer
commits in run order, t_w seconds per record (receive, rebuild the model, append, fsync):
    commit_i = max(finish_i, commit_{i-1}) + t_w.
Efficiency = (sum of task costs) / (P * makespan). Message latency and the writer's dispatch work
are left out (both are small against t_w).

    writer_model.py [--window A,B] COSTS.csv T_W N_TASKS [P ...]
    writer_model.py [--window A,B] --plot OUT.png COSTS.csv N_TASKS [P ...]
COSTS.csv: `pucker catalog export CATALOG --records` (its `seconds` column). T_W in seconds.
N_TASKS: runs of the campaign (e.g. 28584: the 14,292 patterns with <= 16 impurities per cell
of the triangular (4,4) array, two methods each). The column t_w = 0 is the same campaign with
a writer that costs nothing: what is lost there is the tail (the last long runs), not the
writer. --plot draws the simulated efficiency against P for t_w = 6 ms (append + two fsyncs),
0.3 ms (batched commits) and 0 (the tail alone), with the bound min(1, P*/P) of each, into OUT.png
(matplotlib).
"""
import csv
import heapq
import random
import sys


WINDOW = None  # (A, B) from --window; None: dist.c's rule


def window(p):
    if WINDOW is not None:
        return WINDOW[0] * p + WINDOW[1]
    return min(64 * p + 256, max(16 * p + 16, 8192))


def simulate(costs, p, t_w, n_tasks, seed=1):
    rng = random.Random(seed)
    w = window(p)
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


def read_costs(path):
    with open(path) as f:
        return [float(r["seconds"]) for r in csv.DictReader(f)]


def plot(out, costs, n, ps):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    mean = sum(costs) / len(costs)
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    for t_w, colour in ((6e-3, "C3"), (3e-4, "C0"), (0.0, "C2")):
        eff = [simulate(costs, p, t_w, n) for p in ps]
        label = f"t_w = {1e3 * t_w:g} ms" if t_w > 0 else "t_w = 0 (tail only)"
        ax.plot(ps, eff, "o-", color=colour, label=label)
        if t_w > 0:
            ax.plot(ps, [min(1.0, mean / t_w / p) for p in ps], ":", color=colour,
                    label=f"bound min(1, P*/P), P* = {mean / t_w:.0f}")
    ax.set_xscale("log", base=2)
    ax.set_ylim(0.0, 1.05)
    ax.set_xlabel("worker ranks P")
    ax.set_ylabel("efficiency (sum of task costs) / (P x makespan)")
    ax.set_title(f"single writer, {n} runs, mean task {mean:.3f} s")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def main():
    global WINDOW
    if len(sys.argv) >= 3 and sys.argv[1] == "--window":
        try:
            a, b = (int(v) for v in sys.argv[2].split(","))
        except ValueError:
            sys.exit(f"writer_model.py: --window wants A,B (two integers), got {sys.argv[2]!r}")
        WINDOW = (a, b)
        del sys.argv[1:3]
    if len(sys.argv) >= 5 and sys.argv[1] == "--plot":
        costs = read_costs(sys.argv[3])
        n = int(sys.argv[4])
        ps = [int(a) for a in sys.argv[5:]] or [1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024,
                                                 2048, 4096, 8192, 16384]
        plot(sys.argv[2], costs, n, ps)
        return
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    costs = read_costs(sys.argv[1])
    t_w = float(sys.argv[2])
    n = int(sys.argv[3])
    ps = [int(a) for a in sys.argv[4:]] or [1, 2, 8, 64, 1024, 16384]
    mean = sum(costs) / len(costs)
    p_star = mean / t_w if t_w > 0 else float("inf")
    print(f"{len(costs)} task costs: mean {mean:.4f} s, max {max(costs):.3f} s; "
          f"t_w {1e3 * t_w:.3f} ms; writer saturates at P* = mean / t_w = {p_star:.0f}")
    print(f"{n} runs; efficiency of P workers (simulated), with t_w = 0, and the bound min(1, P*/P)")
    print("workers  efficiency  (t_w = 0)  min(1, P*/P)")
    for p in ps:
        e = simulate(costs, p, t_w, n)
        e0 = simulate(costs, p, 0.0, n)
        print(f"{p:7d}  {e:10.3f}  {e0:9.3f}  {min(1.0, p_star / p):12.3f}")


if __name__ == "__main__":
    main()
