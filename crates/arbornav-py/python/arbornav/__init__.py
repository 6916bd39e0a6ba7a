"""arbornav for Python: the primitive-tree planner on any Python environment, with the Rust core doing the work.

    import arbornav
    planner = arbornav.Planner(method="tree", backend="offline", seed=7)
    result = arbornav.run_episode(MyEnv(), planner, record="episode.mcap")
    print(result.summary.success, result.summary.end_reason)

An environment is any object with `task()`, `observe()`, `execute(primitive)` and `goal_reached()` (see
`Environment`), optionally `snapshot()` and `take_motion()` for the recording. docs/python.md has the rest.
"""

from __future__ import annotations

import asyncio
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from . import _native, training
from ._native import ArbornavError, Planner, SimWorld, builtin_scenarios
from ._types import (
    BodySnapshot,
    EpisodeSummary,
    FailureReason,
    Movability,
    ObjectKind,
    Observation,
    PerceivedObject,
    Primitive,
    Rect,
    RobotSpec,
    RobotState,
    RoleStats,
    Side,
    SkillKind,
    SkillOutcome,
    Target,
    TaskSpec,
    Vec2,
    Vec3,
    WorldSnapshot,
)

__version__: str = _native.__version__

__all__ = [
    "ArbornavError",
    "BodySnapshot",
    "Environment",
    "EpisodeResult",
    "EpisodeSummary",
    "FailureReason",
    "METHODS",
    "Movability",
    "ObjectKind",
    "Observation",
    "PerceivedObject",
    "Planner",
    "Primitive",
    "Recording",
    "Rect",
    "RobotSpec",
    "RobotState",
    "RoleStats",
    "Side",
    "SimWorld",
    "SkillKind",
    "SkillOutcome",
    "Target",
    "TaskSpec",
    "Vec2",
    "Vec3",
    "WorldSnapshot",
    "bench",
    "builtin_scenarios",
    "read_recording",
    "run_episode",
    "run_episode_async",
    "run_scenario",
    "training",
]

METHODS: tuple[str, ...] = ("without_replan", "step_based", "failure_based", "cognition_based", "tree")
"""The five planning methods of the paper's Table 1."""

PathLike = str | os.PathLike[str]


@runtime_checkable
class Environment(Protocol):
    """What the planner drives, as a Rust `arbornav_core::Environment` (ground truth stays inside).

    Optional, for the recording only: `snapshot() -> WorldSnapshot | None` (ground truth after each
    observation and primitive) and `take_motion() -> list[WorldSnapshot]` (frames sampled while the last
    primitive ran, oldest first, each returned once). An exception raised by any of these methods ends the
    episode as a failure whose `end_reason` carries its message; the recording stays readable.
    """

    def task(self) -> TaskSpec:
        """The static task; read once, when the episode starts."""
        ...

    def observe(self) -> Observation:
        """Perceives from the robot's current pose and returns its memory of every object seen so far."""
        ...

    def execute(self, primitive: Primitive) -> SkillOutcome:
        """Executes one primitive and says how it went."""
        ...

    def goal_reached(self) -> bool:
        """Whether the robot stands on the goal."""
        ...


@dataclass(frozen=True, slots=True)
class EpisodeResult:
    """What `run_episode` returns."""

    summary: EpisodeSummary
    trace: list[dict[str, Any]]
    """Every event of the episode, in order, as plain values (`arbornav_planner::TimedEvent`'s JSON form:
    `{"time_s": ..., "event": {"event": "executed", ...}}`)."""
    recording: str | None
    """The MCAP file written, if any."""
    error: Exception | None
    """The exception the environment raised, which ended the episode (its message is in
    `summary.end_reason`)."""

    @property
    def success(self) -> bool:
        return self.summary.success

    def events(self, kind: str) -> list[dict[str, Any]]:
        """The events of one kind (`observed`, `llm_call`, `tree`, `advice`, `arborist`, `replanned`,
        `motion`, `executed`, `log`, `started`, `finished`), each with its `time_s`."""
        return [{"time_s": e["time_s"], **e["event"]} for e in self.trace if e["event"]["event"] == kind]

    def primitives(self) -> list[tuple[Primitive, SkillOutcome]]:
        """Every executed primitive with its outcome, in order."""
        return [
            (Primitive._from_native(e["primitive"]), SkillOutcome._from_native(e["outcome"]))
            for e in self.events("executed")
        ]


def _path(value: PathLike | None, name: str) -> str | None:
    if value is None:
        return None
    if not isinstance(value, (str, os.PathLike)):
        raise TypeError(f"{name}: expected a path (str or os.PathLike), got {type(value).__name__}")
    return os.fspath(value)


def _planner(planner: object) -> Planner:
    if not isinstance(planner, Planner):
        raise TypeError(f"planner: expected an arbornav.Planner, got {type(planner).__name__}")
    return planner


def run_episode(env: Environment, planner: Planner, record: PathLike | None = None) -> EpisodeResult:
    """Runs one episode of `env` with `planner` (its method, seed, options and backend), recording it to
    the MCAP file `record` when given. The GIL is released while the planner thinks and waits on its
    model; it is taken back for each call into `env`.

    Raises `TypeError` for an `env` without the protocol's methods or a `task()` that is no `TaskSpec`,
    `ArbornavError` when the episode cannot run (the model is unavailable, the recording cannot be
    written). An exception raised by `env` during the episode is no error here: the episode ends as a
    failure, `result.error` holds the exception; `KeyboardInterrupt` and other `BaseException`s that are
    not `Exception`s are raised again once the recording is closed.
    """
    path = _path(record, "record")
    summary, trace, raised = _native.run_episode(env, _planner(planner), path)
    error: Exception | None = None
    if raised is not None:
        if not isinstance(raised, Exception):
            raise raised
        error = raised
    return EpisodeResult(
        summary=EpisodeSummary._from_native(summary),
        trace=trace,
        recording=path,
        error=error,
    )


async def run_episode_async(env: Environment, planner: Planner, record: PathLike | None = None) -> EpisodeResult:
    """`run_episode` for asyncio: the episode runs in a worker thread (`asyncio.to_thread`) and the event
    loop stays free while the planner waits on its model. `env`'s methods are called from that thread."""
    return await asyncio.to_thread(run_episode, env, planner, record)


def run_scenario(
    scenario: str, planner: Planner, executor: str = "perfect", record: PathLike | None = None
) -> EpisodeResult:
    """Runs one episode of an arbornav-sim scenario (a built-in name such as "S1", or a scenario file)
    entirely in Rust, as `arbornav run` does: `executor` "perfect" (the perfect controller) or "physics"
    (the learned skill policies in Rapier)."""
    path = _path(record, "record")
    if not isinstance(scenario, str):
        raise TypeError(f"scenario: expected a str, got {type(scenario).__name__}")
    summary, trace = _native.run_scenario(scenario, _planner(planner), executor, path)
    return EpisodeResult(summary=EpisodeSummary._from_native(summary), trace=trace, recording=path, error=None)


def bench(
    scenarios: Sequence[str] = ("S1", "S2", "S3", "S4"),
    methods: Sequence[str] = METHODS,
    runs: int = 10,
    *,
    seed: int = 0,
    jobs: int | None = None,
    out: PathLike = "results",
    record: bool = False,
    resume: bool = False,
    cost_cap_usd: float | None = None,
    executor: str = "perfect",
    planner: Planner | None = None,
    **options: Any,
) -> list[dict[str, Any]]:
    """Runs the benchmark (scenarios x methods x runs, episodes in parallel) as `arbornav bench` does, and
    returns one record per finished episode: a flat dict (scenario, method, run, episode_seed, executor,
    success, plan_length, replans, llm_calls, prompt_tokens, completion_tokens, invalid_answers, cost_usd,
    sim_time_s, wall_time_s, end_reason, mcap) — `pandas.DataFrame(records)` loads them.

    `out/episodes.jsonl` is written as by the CLI (and read back with `resume=True`); `record=True` writes
    one MCAP file per episode under `out/mcap/`. The planner's options and backend come from `planner`, or
    from `options` (the keyword arguments of `Planner`, e.g. `backend="openai", k=5`); its method and seed
    are replaced by each episode's. An episode that could not run at all (the model unavailable) raises
    `ArbornavError` naming it after the others are kept; the cost cap stops starting episodes and returns
    those that finished.
    """
    if planner is None:
        planner = Planner(**options)
    elif options:
        raise TypeError(f"bench: give either planner or planner options, not both ({', '.join(options)})")
    if isinstance(scenarios, str) or isinstance(methods, str):
        raise TypeError("scenarios and methods: expected a sequence of names, not a str")
    out_path = _path(out, "out")
    records, _ending, errors, _table = _native.bench(
        _planner(planner),
        list(scenarios),
        list(methods),
        runs,
        seed,
        jobs,
        out_path,
        record,
        resume,
        cost_cap_usd,
        executor,
    )
    if errors:
        listed = "; ".join(f"{stem}: {why}" for stem, why in errors)
        raise ArbornavError(
            f"{len(errors)} episode(s) did not run ({listed}); the {len(records)} finished are in "
            f"{out_path}/episodes.jsonl, rerun with resume=True"
        )
    return records


@dataclass(frozen=True, slots=True)
class Recording:
    """An episode read back from its MCAP recording (`read_recording`)."""

    meta: dict[str, Any]
    """scenario, method, seed, backend, model, executor, versions, scenario file, planner config."""
    summary: EpisodeSummary | None
    """None if the episode did not finish (or the file was cut before it)."""
    events: list[dict[str, Any]]
    """Every event as recorded (the trace of `run_episode`)."""
    trees: list[dict[str, Any]]
    """Every snapshot of the primitive tree, with its `time_s`."""
    llm_calls: list[dict[str, Any]]
    """Every language-model call: role, request, response, usage."""
    primitives: list[dict[str, Any]]
    """Every executed primitive: time_s, step, node, primitive (Primitive), outcome (SkillOutcome)."""
    timeline: list[str]
    """One readable line per event, as `arbornav replay` prints it."""
    message_counts: dict[str, int]
    integrity: str
    """complete, index incomplete, truncated or corrupt."""
    truncated: bool
    notes: list[str]


def read_recording(path: PathLike) -> Recording:
    """Reads a recording made by `run_episode(..., record=...)`, `bench(record=True)` or the CLI (also a
    truncated one, up to its last complete chunk)."""
    p = _path(path, "path")
    assert p is not None
    d = _native.read_recording(p)
    summary = d["summary"]
    return Recording(
        meta=d["meta"],
        summary=None if summary is None else EpisodeSummary._from_native(summary),
        events=d["events"],
        trees=d["trees"],
        llm_calls=d["llm_calls"],
        primitives=d["primitives"],
        timeline=d["timeline"],
        message_counts=d["message_counts"],
        integrity=d["integrity"],
        truncated=d["truncated"],
        notes=d["notes"],
    )
