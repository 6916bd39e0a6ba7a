#!/usr/bin/env python3
"""CI smoke test of the Python binding `arbornav.training` (needs only numpy; CI does not train).

For every skill: builds a small vectorized environment, checks shapes, dtypes and the layout's names, steps it
with seeded random actions past its episode limit, and checks that observations and rewards stay finite, that
every environment ended an episode and went on (auto-reset), that no episode outlived the time limit, that the
same seed gives the same trajectory, and that bad input is a ValueError. Exits non-zero on the first failure.

    python training/smoke_test.py [--num-envs 8] [--steps N]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from arbornav import training


def check(condition: bool, message: str) -> None:
    if not condition:
        raise AssertionError(message)


def observation_names(layout: dict) -> list:
    obs = layout.get("observation_names")
    check(isinstance(obs, list), f"layout has no list of observation names: {layout}")
    return obs


def expect_value_error(what: str, call) -> None:
    try:
        call()
    except ValueError as err:
        print(f"    {what}: ValueError({err})")
        return
    raise AssertionError(f"{what}: expected a ValueError")


def run_episode_steps(skill: str, num_envs: int, seed: int, steps: int):
    """Step a fresh environment with seeded random actions; returns everything it produced."""
    env = training.SkillVecEnv(skill, num_envs, seed)
    rng = np.random.default_rng(seed)
    obs = env.reset()
    frames = [obs]
    rewards, dones, successes = [], [], []
    for _ in range(steps):
        actions = rng.uniform(-1.0, 1.0, size=(num_envs, env.act_dim)).astype(np.float32)
        obs, reward, terminated, truncated, success = env.step(actions)
        frames.append(obs)
        rewards.append(reward)
        dones.append((terminated, truncated))
        successes.append(success)
    return env, frames, rewards, dones, successes


def smoke(skill: str, num_envs: int, steps: int | None) -> None:
    t0 = time.perf_counter()
    env = training.SkillVecEnv(skill, num_envs, 7)
    check(env.num_envs == num_envs, f"num_envs {env.num_envs} != {num_envs}")
    check(env.act_dim == 3, f"act_dim {env.act_dim} != 3")
    check(env.obs_dim > 0, "obs_dim is 0")
    check(env.max_episode_steps > 0, "max_episode_steps is 0")

    layout = env.layout()
    names = observation_names(layout)
    check(len(names) == env.obs_dim, f"{len(names)} observation names for obs_dim {env.obs_dim}")
    check(all(isinstance(n, str) and n for n in names), f"observation names must be non-empty strings: {names}")
    check(len(set(names)) == len(names), f"observation names repeat: {names}")
    check(layout.get("skill") == skill, f"layout skill {layout.get('skill')!r} != {skill!r}")
    check(len(layout.get("action_names", [])) == 3, f"layout action names: {layout.get('action_names')}")
    check(layout.get("max_episode_steps") == env.max_episode_steps, "layout and env disagree on max_episode_steps")

    # Past the time limit, so that every environment must have ended at least one episode.
    n_steps = steps if steps is not None else env.max_episode_steps + 5
    env, frames, rewards, dones, successes = run_episode_steps(skill, num_envs, 7, n_steps)
    for obs in frames:
        check(obs.dtype == np.float32 and obs.shape == (num_envs, env.obs_dim), f"obs {obs.dtype} {obs.shape}")
        check(bool(np.isfinite(obs).all()), "non-finite observation")
    length = np.zeros(num_envs, dtype=np.int64)
    ended = np.zeros(num_envs, dtype=bool)
    episodes = 0
    for reward, (terminated, truncated), success in zip(rewards, dones, successes):
        for arr, dtype in ((reward, np.float32), (terminated, np.bool_), (truncated, np.bool_), (success, np.bool_)):
            check(arr.dtype == dtype and arr.shape == (num_envs,), f"step output {arr.dtype} {arr.shape}")
        check(bool(np.isfinite(reward).all()), "non-finite reward")
        done = terminated | truncated
        check(not bool((success & ~done).any()), "success reported for an episode that did not end")
        length += 1
        check(bool((length <= env.max_episode_steps).all()), "an episode outlived max_episode_steps (no reset)")
        length[done] = 0
        ended |= done
        episodes += int(done.sum())
    if steps is None:
        check(bool(ended.all()), "an environment never ended an episode within max_episode_steps + 5 steps")

    # Same seed, same actions: same trajectory.
    _, frames2, rewards2, _, _ = run_episode_steps(skill, num_envs, 7, min(n_steps, 50))
    for a, b in zip(frames, frames2):
        check(np.array_equal(a, b), "same seed gave different observations")
    for a, b in zip(rewards, rewards2):
        check(np.array_equal(a, b), "same seed gave different rewards")

    expect_value_error("wrong action shape", lambda: env.step(np.zeros((num_envs + 1, 3), np.float32)))
    expect_value_error("1-D actions", lambda: env.step(np.zeros(num_envs * 3, np.float32)))
    expect_value_error("NaN action", lambda: env.step(np.full((num_envs, 3), np.nan, np.float32)))
    # The env still works after rejected input.
    obs, *_ = env.step(np.zeros((num_envs, 3), np.float32))
    check(bool(np.isfinite(obs).all()), "non-finite observation after rejected input")

    dt = time.perf_counter() - t0
    print(
        f"  {skill}: obs_dim {env.obs_dim}, {len(rewards)} steps x {num_envs} envs, {episodes} episodes ended, "
        f"mean reward {float(np.mean(rewards)):.4f}, {dt:.2f} s"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--num-envs", type=int, default=8)
    parser.add_argument("--steps", type=int, help="steps per skill (default: max_episode_steps + 5)")
    args = parser.parse_args()
    print(f"arbornav.training {training.__version__}, skills {training.SKILLS}")
    expect_value_error("unknown skill", lambda: training.SkillVecEnv("fly", 4, 0))
    expect_value_error("zero environments", lambda: training.SkillVecEnv("walk_to", 0, 0))
    for skill in training.SKILLS:
        smoke(skill, args.num_envs, args.steps)
    print("smoke test passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
