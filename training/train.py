#!/usr/bin/env python3
"""Train one arbornav skill policy with PPO (rsl-rl-lib) on the Rust simulator, export it to ONNX, evaluate it.

    python training/train.py --skill walk_to [--steps N] [--num-envs N] [--seed S] [--out policies/]

Writes `<out>/<skill>.onnx` (input `obs` [1, obs_dim] f32 -> output `actions` [1, 3] f32: the mean of the
Gaussian policy, observation normalizer inside the graph, no squashing; the runtime clips to [-1, 1]) and the
sidecar `<out>/<skill>.json` in the `arbornav-policy/1` format (docs/policies.md). The environment is
`arbornav.training.SkillVecEnv` (crates/arbornav-py), the same Rust code that the physics executor runs.

Everything that decides a result is seeded: the same command on the same machine gives the same policy.
See training/README.md for the command that trains all three skills and for the measured numbers.
"""

from __future__ import annotations

import argparse
import copy
import importlib.metadata as metadata
import json
import os
import platform
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from arbornav import training
from rsl_rl.env import VecEnv
from rsl_rl.runners import OnPolicyRunner

SKILLS = ("walk_to", "push_to", "climb_onto")
# Used only if the layout does not give them (it does: arbornav_skills::SkillLayout).
ACTION_NAMES = ["vx", "vy", "wz"]
ACTION_SCALE = [1.0, 0.4, 1.5]
POLICY_FORMAT = "arbornav-policy/1"

# Per-skill defaults: the settings the committed policies were trained with (training/README.md).
DEFAULTS = {
    "walk_to": {"steps": 3_000_000, "num_envs": 128},
    "push_to": {"steps": 2_000_000, "num_envs": 128},
    "climb_onto": {"steps": 600_000, "num_envs": 128},
}


class ArbornavVecEnv(VecEnv):
    """`arbornav.training.SkillVecEnv` as an rsl-rl `VecEnv` (CPU tensors, one observation group "policy").

    rsl-rl wants `dones` = terminated or truncated and `extras["time_outs"]` = truncated, so that it bootstraps
    the value of a state cut off by the time limit instead of treating it as terminal.
    """

    def __init__(self, skill: str, num_envs: int, seed: int) -> None:
        self.env = training.SkillVecEnv(skill, num_envs, seed)
        self.num_envs = self.env.num_envs
        self.num_actions = self.env.act_dim
        self.max_episode_length = int(self.env.max_episode_steps)
        self.device = "cpu"
        self.cfg = {"skill": skill, "num_envs": num_envs, "seed": seed}
        self.episode_length_buf = torch.zeros(self.num_envs, dtype=torch.long)
        self._obs = torch.from_numpy(self.env.reset())
        self.env_steps = 0
        self.panics: list[dict] = []
        # Finished-episode statistics since the last `take_stats()`.
        self._return = np.zeros(self.num_envs, dtype=np.float64)
        self._stats = {"episodes": 0, "successes": 0, "return_sum": 0.0, "length_sum": 0}

    def get_observations(self) -> TensorDict:
        return TensorDict({"policy": self._obs}, batch_size=[self.num_envs])

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        # The Rust side clips to [-1, 1]; clipping here too keeps the sampled Gaussian tails out of the env.
        act = actions.detach().clamp(-1.0, 1.0).numpy().astype(np.float32, copy=False)
        try:
            obs, reward, terminated, truncated, success = self.env.step(act)
        except RuntimeError as err:
            if "panicked" not in str(err):
                raise
            return self._recover(err)
        self.env_steps += self.num_envs
        self.episode_length_buf += 1
        done = terminated | truncated
        self._return += reward
        if done.any():
            ended = np.flatnonzero(done)
            self._stats["episodes"] += len(ended)
            self._stats["successes"] += int(success[ended].sum())
            self._stats["return_sum"] += float(self._return[ended].sum())
            self._stats["length_sum"] += int(self.episode_length_buf[ended].sum())
            self._return[ended] = 0.0
            self.episode_length_buf[torch.from_numpy(ended)] = 0
        self._obs = torch.from_numpy(obs)
        extras = {"time_outs": torch.from_numpy(truncated).float()}
        return (
            self.get_observations(),
            torch.from_numpy(reward),
            torch.from_numpy(done).long(),
            extras,
        )

    def _recover(self, err: RuntimeError) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        """A simulator panic (a Rust bug: see training/README.md): restart every episode and report all of
        them as cut off by time, so PPO bootstraps their values instead of learning from the crash. Counted
        in the sidecar (`training.simulator_panics`); these episodes are left out of the statistics."""
        self.panics.append({"env_steps": self.env_steps, "error": str(err)[:300]})
        print(f"[{self.cfg['skill']}] simulator panic at {self.env_steps} env steps, all episodes restarted: {err}", flush=True)
        self._obs = torch.from_numpy(self.env.reset())
        self.env_steps += self.num_envs
        self.episode_length_buf[:] = 0
        self._return[:] = 0.0
        extras = {"time_outs": torch.ones(self.num_envs)}
        return (
            self.get_observations(),
            torch.zeros(self.num_envs),
            torch.ones(self.num_envs, dtype=torch.long),
            extras,
        )

    def take_stats(self) -> dict:
        """Success rate, mean return and mean length of the episodes finished since the last call."""
        s = self._stats
        n = max(s["episodes"], 1)
        out = {
            "episodes": s["episodes"],
            "success_rate": s["successes"] / n,
            "mean_return": s["return_sum"] / n,
            "mean_length": s["length_sum"] / n,
        }
        self._stats = {"episodes": 0, "successes": 0, "return_sum": 0.0, "length_sum": 0}
        return out


def train_cfg(args: argparse.Namespace) -> dict:
    """The rsl-rl runner configuration (all PPO hyperparameters live here)."""
    hidden = [args.hidden] * args.layers
    return {
        "num_steps_per_env": args.rollout,
        "save_interval": 10**9,
        "check_for_nan": True,
        "obs_groups": {"actor": ["policy"], "critic": ["policy"]},
        "algorithm": {
            "class_name": "PPO",
            "num_learning_epochs": 5,
            "num_mini_batches": 4,
            "clip_param": 0.2,
            "gamma": args.gamma,
            "lam": 0.95,
            "value_loss_coef": 1.0,
            "entropy_coef": args.entropy,
            "learning_rate": 1e-3,
            "max_grad_norm": 1.0,
            "use_clipped_value_loss": True,
            "schedule": "adaptive",
            "desired_kl": 0.01,
        },
        "actor": {
            "class_name": "MLPModel",
            "hidden_dims": hidden,
            "activation": "elu",
            "obs_normalization": True,
            "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": args.init_std, "std_type": "scalar"},
        },
        "critic": {
            "class_name": "MLPModel",
            "hidden_dims": hidden,
            "activation": "elu",
            "obs_normalization": True,
        },
    }


def deterministic_actor(runner: OnPolicyRunner) -> torch.nn.Module:
    """The exported module: normalizer + MLP, returning the Gaussian's mean (rsl-rl's ONNX wrapper)."""
    module = runner.alg.get_policy().as_onnx(verbose=False)
    module.to("cpu")
    module.eval()
    return module


def torch_act(actor: torch.nn.Module):
    """The torch actor as a batch function: float32 (n, obs_dim) -> clipped actions (n, 3)."""

    def act(obs: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            return actor(torch.from_numpy(obs)).clamp(-1.0, 1.0).numpy()

    return act


def evaluate(act_fn, skill: str, episodes: int, seed: int) -> dict:
    """Deterministic evaluation: `episodes` environments, the first episode of each, mean action clipped.

    One environment per episode (rather than the first N episodes to end) so that short episodes are not
    over-represented.
    """
    env = training.SkillVecEnv(skill, episodes, seed)
    obs = env.reset()
    finished = np.zeros(episodes, dtype=bool)
    succeeded = np.zeros(episodes, dtype=bool)
    lengths = np.zeros(episodes, dtype=np.int64)
    panics: list[dict] = []
    steps = 0
    while not finished.all():
        act = act_fn(obs)
        try:
            obs, _reward, terminated, truncated, success = env.step(act)
        except RuntimeError as err:
            if "panicked" not in str(err):
                raise
            # A simulator panic (a Rust bug): the unfinished episodes count as failures.
            panics.append({"step": steps, "unfinished": int((~finished).sum()), "error": str(err)[:300]})
            print(f"[{skill}] evaluation: simulator panic at step {steps}, {int((~finished).sum())} unfinished episodes count as failures", flush=True)
            break
        steps += 1
        ended = (terminated | truncated) & ~finished
        succeeded[ended] = success[ended]
        lengths[ended] = steps
        finished |= ended
        if steps > 10 * env.max_episode_steps:
            raise RuntimeError(f"evaluation of {skill}: episodes did not end after {steps} steps")
    return {
        "episodes": episodes,
        "success_rate": float(succeeded.mean()),
        "seed": seed,
        "mean_length_steps": float(lengths[finished].mean()) if finished.any() else 0.0,
        "simulator_panics": panics,
    }


def export_onnx(actor: torch.nn.Module, obs_dim: int, path: Path, sample_obs: np.ndarray) -> dict:
    """Export to ONNX ([1, obs_dim] -> [1, 3], weights inside the file), check it with onnx's checker and
    compare onnx's reference evaluator with torch on real observations."""
    import onnx
    from onnx.reference import ReferenceEvaluator

    path.parent.mkdir(parents=True, exist_ok=True)
    dummy = torch.zeros(1, obs_dim)
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp) / path.name
        torch.onnx.export(
            actor,
            (dummy,),
            str(tmp_path),
            input_names=["obs"],
            output_names=["actions"],
            opset_version=18,
            dynamo=True,
            external_data=False,
            optimize=True,
        )
        model = onnx.load(str(tmp_path))
    onnx.checker.check_model(model, full_check=True)
    (inp,) = model.graph.input
    (out,) = model.graph.output
    in_shape = [d.dim_value for d in inp.type.tensor_type.shape.dim]
    out_shape = [d.dim_value for d in out.type.tensor_type.shape.dim]
    if in_shape != [1, obs_dim] or out_shape != [1, 3]:
        raise RuntimeError(f"exported graph has input {in_shape} and output {out_shape}, expected [1, {obs_dim}] -> [1, 3]")
    if inp.type.tensor_type.elem_type != onnx.TensorProto.FLOAT:
        raise RuntimeError("exported graph input is not float32")
    onnx.save(model, str(path))

    ref = ReferenceEvaluator(model)
    max_err = 0.0
    with torch.inference_mode():
        for row in sample_obs:
            x = row[None, :].astype(np.float32)
            (y_onnx,) = ref.run(None, {inp.name: x})
            y_torch = actor(torch.from_numpy(x)).numpy()
            max_err = max(max_err, float(np.abs(y_onnx - y_torch).max()))
    if max_err > 1e-4:
        raise RuntimeError(f"ONNX and torch outputs differ by {max_err}")
    ops = sorted({node.op_type for node in model.graph.node})
    return {"checked": True, "max_abs_diff_vs_torch": max_err, "ops": ops, "opset": model.opset_import[0].version}


def machine() -> str:
    model = platform.processor() or "unknown CPU"
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout.splitlines():
            if line.startswith("Model name:"):
                model = line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return f"{os.cpu_count()} vCPU {model}, {platform.system()} {platform.machine()}, 1 torch thread"


def source_revision() -> str:
    """The git commit of the simulator sources the binding was built from, and whether they had changes.

    train_all.sh records it when it builds the binding (`ARBORNAV_SOURCE_REVISION`); otherwise it is read now,
    which is only right if the sources did not change since the binding was built."""
    if os.environ.get("ARBORNAV_SOURCE_REVISION"):
        return os.environ["ARBORNAV_SOURCE_REVISION"]
    root = Path(__file__).resolve().parent.parent
    try:
        commit = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=root, capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", "crates/arbornav-core/src", "crates/arbornav-sim/src", "crates/arbornav-skills/src", "crates/arbornav-py/src"],
            cwd=root, capture_output=True, text=True, check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + (" with uncommitted simulator changes" if dirty else "")


def layout_names(layout: dict) -> list[str]:
    """The observation names of `SkillVecEnv.layout()` (the list the Rust loader compares with)."""
    obs = layout.get("observation_names")
    if not isinstance(obs, list) or not all(isinstance(n, str) for n in obs):
        raise RuntimeError(f"cannot find the observation names in the layout: {json.dumps(layout)}")
    return obs


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--skill", required=True, choices=SKILLS)
    parser.add_argument("--steps", type=int, help="environment steps (all envs together); default per skill")
    parser.add_argument("--num-envs", type=int, help="parallel environments; default per skill")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("policies"))
    parser.add_argument("--rollout", type=int, default=32, help="steps per env per PPO iteration")
    parser.add_argument("--hidden", type=int, default=128, help="hidden units per layer (actor and critic)")
    parser.add_argument("--layers", type=int, default=2)
    parser.add_argument("--gamma", type=float, default=0.99)
    parser.add_argument("--entropy", type=float, default=0.005)
    parser.add_argument("--init-std", type=float, default=0.6)
    parser.add_argument("--eval-episodes", type=int, default=200)
    parser.add_argument("--eval-seed", type=int, default=12345)
    parser.add_argument("--log-every", type=int, default=10, help="print statistics every N iterations")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (the machine is shared)")
    args = parser.parse_args()
    args.steps = args.steps or DEFAULTS[args.skill]["steps"]
    args.num_envs = args.num_envs or DEFAULTS[args.skill]["num_envs"]

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)

    env = ArbornavVecEnv(args.skill, args.num_envs, args.seed)
    layout = env.env.layout()
    names = layout_names(layout)
    if len(names) != env.env.obs_dim:
        raise RuntimeError(f"layout has {len(names)} observation names, env obs_dim is {env.env.obs_dim}")
    cfg = train_cfg(args)
    runner = OnPolicyRunner(env, copy.deepcopy(cfg), log_dir=None, device="cpu")
    per_iter = args.num_envs * args.rollout
    iterations = max(1, -(-args.steps // per_iter))
    print(
        f"[{args.skill}] obs_dim={env.env.obs_dim} num_envs={args.num_envs} rollout={args.rollout} "
        f"iterations={iterations} ({iterations * per_iter} env steps) max_episode_steps={env.max_episode_length}",
        flush=True,
    )
    history = []
    start = time.perf_counter()
    for it in range(iterations):
        # learn(1) per iteration: rsl-rl's console logger needs a log dir (tensorboard); these stats are ours.
        runner.learn(num_learning_iterations=1)
        if (it + 1) % args.log_every == 0 or it + 1 == iterations:
            stats = env.take_stats()
            elapsed = time.perf_counter() - start
            std = runner.alg.get_policy().distribution.std_param.detach().mean().item()
            row = {"iteration": it + 1, "env_steps": env.env_steps, "wall_s": round(elapsed, 1), "action_std": round(std, 3)}
            row.update({k: round(v, 4) if isinstance(v, float) else v for k, v in stats.items()})
            history.append(row)
            print(
                f"[{args.skill}] it {it + 1}/{iterations} steps {env.env_steps} "
                f"{env.env_steps / elapsed:.0f} steps/s  episodes {stats['episodes']} "
                f"success {stats['success_rate']:.3f} return {stats['mean_return']:.2f} "
                f"length {stats['mean_length']:.1f} std {std:.3f} lr {runner.alg.learning_rate:.2e}",
                flush=True,
            )
    wall_s = time.perf_counter() - start

    actor = deterministic_actor(runner)
    evaluation = evaluate(torch_act(actor), args.skill, args.eval_episodes, args.eval_seed)
    print(f"[{args.skill}] evaluation: {json.dumps(evaluation)}", flush=True)

    sample_env = training.SkillVecEnv(args.skill, 32, args.eval_seed + 1)
    onnx_path = args.out / f"{args.skill}.onnx"
    export = export_onnx(actor, env.env.obs_dim, onnx_path, sample_env.reset())
    print(f"[{args.skill}] wrote {onnx_path}: {json.dumps(export)}", flush=True)

    command = " ".join(shlex.quote(a) for a in ["python", "training/train.py", *sys.argv[1:]])
    sidecar = {
        "format": POLICY_FORMAT,
        "skill": args.skill,
        "onnx": onnx_path.name,
        "observation": {"dim": env.env.obs_dim, "names": names},
        "action": {
            "dim": env.env.act_dim,
            "names": layout.get("action_names", ACTION_NAMES),
            "scale": layout.get("action_scale", ACTION_SCALE),
            "clip": 1.0,
        },
        "normalization": "in_graph",
        "control_hz": float(layout.get("control_hz", 10.0)),
        "training": {
            "algorithm": "PPO",
            "library": f"rsl-rl-lib {metadata.version('rsl-rl-lib')}",
            "steps": env.env_steps,
            "seed": args.seed,
            "num_envs": args.num_envs,
            "wall_s": round(wall_s, 1),
            "machine": machine(),
            "command": command,
            "versions": {
                "torch": torch.__version__,
                "onnx": metadata.version("onnx"),
                "rsl-rl-lib": metadata.version("rsl-rl-lib"),
                "arbornav": training.__version__,
                "source": source_revision(),
            },
            "simulator_fingerprint": training.simulator_fingerprint(args.skill),
            "hyperparameters": {
                "rollout_steps_per_env": args.rollout,
                "iterations": iterations,
                "hidden_dims": cfg["actor"]["hidden_dims"],
                "activation": "elu",
                "init_std": args.init_std,
                "algorithm": {k: v for k, v in cfg["algorithm"].items() if k != "class_name"},
            },
            "export": export,
            "simulator_panics": env.panics,
            "curve": history,
        },
        "evaluation": {
            "episodes": evaluation["episodes"],
            "success_rate": evaluation["success_rate"],
            "seed": evaluation["seed"],
            "policy": "torch actor in eval mode, deterministic mean action clipped to [-1, 1]",
            "mean_length_steps": evaluation["mean_length_steps"],
            "simulator_panics": len(evaluation["simulator_panics"]),
        },
    }
    sidecar_path = args.out / f"{args.skill}.json"
    sidecar_path.write_text(json.dumps(sidecar, indent=2) + "\n")

    # The files as the Rust runtime loads them (sidecar checks + tract), evaluated on the same episodes.
    tract_policy = training.TractPolicy(str(args.out), args.skill)
    tract_eval = evaluate(tract_policy.act, args.skill, args.eval_episodes, args.eval_seed)
    print(f"[{args.skill}] evaluation with tract: {json.dumps(tract_eval)}", flush=True)
    sidecar["evaluation"]["tract_success_rate"] = tract_eval["success_rate"]
    sidecar["evaluation"]["tract"] = "the committed files loaded by arbornav_skills::Policy (tract-onnx), same episodes"
    sidecar_path.write_text(json.dumps(sidecar, indent=2) + "\n")
    print(f"[{args.skill}] wrote {sidecar_path} (train {wall_s:.0f} s, success {evaluation['success_rate']:.3f})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
