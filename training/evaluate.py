#!/usr/bin/env python3
"""Evaluate committed policy files closed-loop, as the Rust runtime runs them (numpy + arbornav.training only).

    python training/evaluate.py [--policies policies] [--skill walk_to ...] [--episodes 200] [--seed 12345]

Each policy is loaded with `arbornav.training.TractPolicy` (arbornav_skills::Policy: the sidecar checks, then
tract-onnx) and run on `--episodes` fresh `SkillVecEnv` episodes, one environment per episode, first episode of
each; prints the success rate, the mean length of the successful episodes and how the others failed (time
limit, or terminated: left the hall, lost the box). Use it to check that the
committed policies still hold after the simulator changed (train.py's own evaluation ran at training time).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from arbornav import training


def evaluate(policy_dir: str, skill: str, episodes: int, seed: int) -> dict:
    policy = training.TractPolicy(policy_dir, skill)
    env = training.SkillVecEnv(skill, episodes, seed)
    obs = env.reset()
    finished = np.zeros(episodes, dtype=bool)
    succeeded = np.zeros(episodes, dtype=bool)
    lengths = np.zeros(episodes, dtype=np.int64)
    timed_out = np.zeros(episodes, dtype=bool)
    panic = None
    steps = 0
    t0 = time.perf_counter()
    while not finished.all() and steps <= env.max_episode_steps:
        try:
            obs, _reward, terminated, truncated, success = env.step(policy.act(obs))
        except RuntimeError as err:
            if "panicked" not in str(err):
                raise
            panic = str(err)[:300]
            break
        steps += 1
        ended = (terminated | truncated) & ~finished
        succeeded[ended] = success[ended]
        timed_out[ended] = truncated[ended]
        lengths[ended] = steps
        finished |= ended
    return {
        "skill": skill,
        "episodes": episodes,
        "seed": seed,
        "success_rate": float(succeeded.mean()),
        "mean_success_length_steps": float(lengths[succeeded].mean()) if succeeded.any() else 0.0,
        "failed_timeout": int(timed_out.sum()),
        "failed_terminated": int((finished & ~succeeded & ~timed_out).sum()),
        "unfinished": int((~finished).sum()),
        "simulator_panic": panic,
        "wall_s": round(time.perf_counter() - t0, 2),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policies", default="policies")
    parser.add_argument("--skill", action="append", choices=training.SKILLS)
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=12345)
    args = parser.parse_args()
    for skill in args.skill or training.SKILLS:
        print(json.dumps(evaluate(args.policies, skill, args.episodes, args.seed)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
