#!/usr/bin/env python3
"""Wall time of one episode driven from Python against the same episode driven from Rust.

    python scripts/py_timing.py [--scenario S4] [--method tree] [--seeds 0-9] [--repeat 3]

For each seed, the same episode (scenario, method, seed, offline backend) runs twice, interleaved, `repeat`
times each: driven from Rust (`arbornav.run_scenario`: arbornav-sim's PerfectEnv inside `EpisodeRun`, the
episode `arbornav run` runs) and driven from Python (`arbornav.run_episode` on examples/python/sim_env.py's
`SimEnv`, a Python object whose every method calls the same world through the Python vocabulary, so each
observation and primitive crosses the boundary twice). Both runs must execute the same primitives. Prints
the median wall time of each per seed and the ratio Python / Rust of the totals; exits 1 above --max-ratio.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import arbornav

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples" / "python"))
from sim_env import SimEnv  # noqa: E402


def seeds(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="S4")
    p.add_argument("--method", default="tree")
    p.add_argument("--seeds", type=seeds, default=seeds("0-9"))
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--max-ratio", type=float, default=1.5)
    a = p.parse_args()

    total_rust = total_py = 0.0
    print(f"{a.scenario} {a.method}, offline backend, arbornav {arbornav.__version__}")
    print(f"{'seed':>4} {'primitives':>10} {'rust s':>9} {'python s':>9} {'ratio':>6}")
    for seed in a.seeds:
        planner = arbornav.Planner(method=a.method, backend="offline", seed=seed)
        rust, py = [], []
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            r = arbornav.run_scenario(a.scenario, planner)
            rust.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            q = arbornav.run_episode(SimEnv(a.scenario, seed), planner)
            py.append(time.perf_counter() - t0)
            same = [(str(x), o.failure) for x, o in r.primitives()] == [(str(x), o.failure) for x, o in q.primitives()]
            if not same:
                print(f"seed {seed}: the two episodes differ", file=sys.stderr)
                return 1
        mr, mp = statistics.median(rust), statistics.median(py)
        total_rust += mr
        total_py += mp
        print(f"{seed:>4} {r.summary.plan_length:>10} {mr:>9.4f} {mp:>9.4f} {mp / mr:>6.2f}")
    ratio = total_py / total_rust
    print(f"total: rust {total_rust:.3f} s, python {total_py:.3f} s, ratio python/rust {ratio:.3f}")
    return 0 if ratio <= a.max_ratio else 1


if __name__ == "__main__":
    sys.exit(main())
