from typing import Any

import numpy as np
import numpy.typing as npt

SKILLS: list[str]
__version__: str

class SkillVecEnv:
    """`num_envs` independent episodes of one skill, stepped together at the skill's control rate."""

    def __init__(self, skill: str, num_envs: int, seed: int = 0) -> None: ...
    @property
    def skill(self) -> str: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def act_dim(self) -> int: ...
    @property
    def max_episode_steps(self) -> int: ...
    def layout_json(self) -> str: ...
    def layout(self) -> dict[str, Any]: ...
    def reset(self) -> npt.NDArray[np.float32]: ...
    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float32],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
    ]: ...

class TractPolicy:
    """A committed skill policy (ONNX + sidecar) loaded as the Rust runtime loads it."""

    def __init__(self, dir: str, skill: str) -> None: ...
    @property
    def obs_dim(self) -> int: ...
    def act(self, obs: npt.ArrayLike) -> npt.NDArray[np.float32]: ...

def simulator_fingerprint(skill: str) -> str:
    """The fingerprint of the simulator this binding was built with, as `skill`'s policy meets it (written
    into each sidecar)."""
    ...
