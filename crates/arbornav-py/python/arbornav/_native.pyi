# Stubs of the Rust extension module arbornav._native (crates/arbornav-py/src/lib.rs).
from types import ModuleType
from typing import Any

from ._types import Observation, Primitive, SkillOutcome, TaskSpec, WorldSnapshot

__version__: str
training: ModuleType

class ArbornavError(RuntimeError):
    """An error of arbornav's Rust code, with its message."""

class Planner:
    """A planning method with the CLI's planner options and a language-model backend.

    backend: "offline" (the symbolic stand-in, no network, the default), "openai" (any OpenAI-compatible
    endpoint: base_url or $OPENAI_BASE_URL, model or $ARBORNAV_MODEL, the key from $OPENAI_API_KEY only),
    "replay" (answers from `cassette`), "manual" (requests written to `manual_dir`, answers read back).
    """

    def __init__(
        self,
        method: str = "tree",
        backend: str = "offline",
        *,
        seed: int = 0,
        k: int = 3,
        gamma: float = 0.9,
        aggregator: str = "sum",
        backup: str = "robust",
        step_cost: float = 0.1,
        open_plans: str = "best_plan",
        prompts: str = "v3",
        reasoning: bool = True,
        temperature: float = 0.7,
        pricing: str | None = None,
        price_as: str | None = None,
        base_url: str | None = None,
        model: str | None = None,
        structured: str = "auto",
        timeout_secs: float = 120.0,
        max_retries: int = 4,
        max_concurrency: int = 8,
        rpm: int | None = None,
        tpm: int | None = None,
        cassette: str | None = None,
        record_cassette: str | None = None,
        manual_dir: str = "manual",
    ) -> None: ...
    @property
    def method(self) -> str: ...
    @property
    def seed(self) -> int: ...
    @property
    def backend(self) -> str: ...
    @property
    def model(self) -> str: ...
    def with_seed(self, seed: int, method: str | None = None) -> Planner: ...
    def caption(self) -> str: ...

class SimWorld:
    """arbornav-sim's world of one scenario with the perfect controller, through the Python vocabulary."""

    def __init__(self, scenario: str = "S1", seed: int = 0) -> None: ...
    def task(self) -> TaskSpec: ...
    def observe(self) -> Observation: ...
    def execute(self, primitive: Primitive) -> SkillOutcome: ...
    def goal_reached(self) -> bool: ...
    def snapshot(self) -> WorldSnapshot | None: ...

def run_episode(
    env: object, planner: Planner, record: str | None = None
) -> tuple[dict[str, Any], list[dict[str, Any]], BaseException | None]: ...
def run_scenario(
    scenario: str, planner: Planner, executor: str = "perfect", record: str | None = None
) -> tuple[dict[str, Any], list[dict[str, Any]]]: ...
def bench(
    planner: Planner,
    scenarios: list[str],
    methods: list[str],
    runs: int,
    seed: int,
    jobs: int | None,
    out: str | None,
    record: bool,
    resume: bool,
    cost_cap_usd: float | None,
    executor: str,
) -> tuple[list[dict[str, Any]], str, list[tuple[str, str]], str]: ...
def read_recording(path: str) -> dict[str, Any]: ...
def builtin_scenarios() -> list[str]: ...
def _default_robot() -> dict[str, Any]: ...
