"""Driving arbornav-sim's world from Python: a template for wrapping a simulator (IsaacLab, MuJoCo, Genesis).

`SimEnv` is a Python environment that delegates to a simulator object, here `arbornav.SimWorld` (the Rapier
world, perception and perfect controller of arbornav-sim, behind the Python vocabulary). To put the planner
on your own simulator, keep `SimEnv`'s shape and replace each `self.world....` call by your code: `task()`
from your scene description, `observe()` from your perception (or ground truth), `execute()` by running
your skill policies until the primitive ends, `snapshot()` from your simulator's state for the recording.
docs/python.md shows the IsaacLab and MuJoCo versions.

    python examples/python/sim_env.py [--scenario S1] [--method tree] [--seed 0] [--record sim.mcap]

Exits 0 when the robot reaches the goal.
"""

from __future__ import annotations

import argparse
import sys

import arbornav
from arbornav import Observation, Primitive, SkillOutcome, TaskSpec, WorldSnapshot


class SimEnv:
    """The environment protocol over a simulator: every method is one call into it."""

    def __init__(self, scenario: str, seed: int) -> None:
        self.world = arbornav.SimWorld(scenario, seed)
        self.executed: list[str] = []

    def task(self) -> TaskSpec:
        return self.world.task()

    def observe(self) -> Observation:
        return self.world.observe()

    def execute(self, primitive: Primitive) -> SkillOutcome:
        self.executed.append(str(primitive))
        return self.world.execute(primitive)

    def goal_reached(self) -> bool:
        return self.world.goal_reached()

    def snapshot(self) -> WorldSnapshot | None:
        return self.world.snapshot()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="S1", help="built-in name (S1..S4) or scenario file")
    parser.add_argument("--method", default="tree", choices=arbornav.METHODS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--record", default=None, help="MCAP file to write")
    args = parser.parse_args()

    planner = arbornav.Planner(method=args.method, backend="offline", seed=args.seed)
    env = SimEnv(args.scenario, args.seed)
    result = arbornav.run_episode(env, planner, record=args.record)
    for line in env.executed:
        print(f"  {line}")
    s = result.summary
    print(f"{args.scenario} {args.method}: {'SUCCESS' if s.success else 'FAILURE'} ({s.end_reason}), "
          f"{s.plan_length} primitives, {s.llm_calls} LLM calls, {s.wall_time_s:.3f} s wall time")
    return 0 if s.success else 1


if __name__ == "__main__":
    sys.exit(main())
