"""arbornav's vectorized skill environments for PPO training (training/): the same Rust simulator the
physics executor runs, batched (`SkillVecEnv`), and the ONNX policy loader (`TractPolicy`)."""

from ._native import training as _training

SkillVecEnv = _training.SkillVecEnv
TractPolicy = _training.TractPolicy
simulator_fingerprint = _training.simulator_fingerprint
SKILLS: list[str] = _training.SKILLS
__version__: str = _training.__version__

__all__ = ["SKILLS", "SkillVecEnv", "TractPolicy", "__version__", "simulator_fingerprint"]
