"""The arbornav Python package: the protocol, the backends that need no network, failures inside the user's
environment, wrong types, the benchmark's records and recordings (run by scripts/ci-py.sh)."""

from __future__ import annotations

import asyncio
import json
import threading
import time
from pathlib import Path
from typing import Any

import pytest

import arbornav
from arbornav import (
    FailureReason,
    Movability,
    ObjectKind,
    Observation,
    PerceivedObject,
    Primitive,
    RobotSpec,
    RobotState,
    Side,
    SkillOutcome,
    Target,
    TaskSpec,
)
from custom_env import Dock
from sim_env import SimEnv


def offline(**kw: Any) -> arbornav.Planner:
    return arbornav.Planner(method="tree", backend="offline", seed=7, **kw)


def plan(result: arbornav.EpisodeResult) -> list[tuple[str, str | None]]:
    return [(str(p), None if o.failure is None else o.failure.value) for p, o in result.primitives()]


# ---- the protocol ----------------------------------------------------------------------------------------


def test_python_environment_reaches_the_goal_and_records(tmp_path: Path) -> None:
    mcap = tmp_path / "dock.mcap"
    result = arbornav.run_episode(Dock(), offline(), record=mcap)
    assert result.success, result.summary.end_reason
    assert result.summary.end_reason == "goal reached"
    assert result.error is None
    steps = plan(result)
    # The pallet is bolted down: the first push fails and the crate, found later, is used.
    assert ("immovable" in [why for _, why in steps]) and any("crate" in p for p, _ in steps)
    assert result.trace[0]["event"]["event"] == "started"
    assert result.trace[-1]["event"]["event"] == "finished"
    assert result.summary.llm_calls > 0 and result.summary.cost_usd > 0

    rec = arbornav.read_recording(mcap)
    assert rec.integrity == "complete" and not rec.truncated
    assert rec.summary == result.summary
    assert rec.meta["executor"] == "python" and rec.meta["scenario"] == "dock"
    assert rec.meta["planner_config"]["method"] == "tree"
    assert len(rec.llm_calls) == result.summary.llm_calls
    assert rec.trees and all("nodes" in t for t in rec.trees)
    assert [str(p["primitive"]) for p in rec.primitives] == [p for p, _ in steps]
    assert any("goal reached" in line for line in rec.timeline)
    assert rec.message_counts["/primitives"] == len(steps)


def test_episodes_are_deterministic() -> None:
    a = arbornav.run_episode(Dock(), offline())
    b = arbornav.run_episode(Dock(), offline())
    assert plan(a) == plan(b)
    assert [e["request"] for e in a.events("llm_call")] == [e["request"] for e in b.events("llm_call")]
    assert (a.summary.llm_calls, a.summary.cost_usd) == (b.summary.llm_calls, b.summary.cost_usd)


def test_sim_world_from_python_matches_the_rust_driven_episode() -> None:
    planner = arbornav.Planner(method="tree", seed=3)
    from_python = arbornav.run_episode(SimEnv("S1", 3), planner)
    from_rust = arbornav.run_scenario("S1", planner)
    assert from_python.success and from_rust.success
    assert plan(from_python) == plan(from_rust)
    assert from_python.summary.llm_calls == from_rust.summary.llm_calls
    assert from_python.summary.cost_usd == from_rust.summary.cost_usd


def test_asyncio_variant_keeps_the_loop_free() -> None:
    async def main() -> tuple[arbornav.EpisodeResult, int]:
        ticks = 0

        async def ticker() -> None:
            nonlocal ticks
            while True:
                ticks += 1
                await asyncio.sleep(0.001)

        t = asyncio.create_task(ticker())
        result = await arbornav.run_episode_async(Dock(), offline())
        t.cancel()
        return result, ticks

    result, ticks = asyncio.run(main())
    assert result.success and ticks > 0


def test_vocabulary_round_trips_through_rust() -> None:
    world = arbornav.SimWorld("S2", 1)
    task = world.task()
    assert isinstance(task, TaskSpec) and task.max_primitives == 10
    obs = world.observe()
    assert isinstance(obs, Observation) and obs.objects
    assert all(isinstance(o, PerceivedObject) for o in obs.objects)
    outcome = world.execute(Primitive.climb_onto(task.goal_object))
    assert isinstance(outcome, SkillOutcome) and outcome.failure is not None
    snap = world.snapshot()
    assert snap is not None and snap.bodies
    assert RobotSpec()._to_native() == arbornav._native._default_robot()


# ---- backends without network ----------------------------------------------------------------------------


def test_replay_backend_reproduces_a_recorded_cassette(tmp_path: Path) -> None:
    cassette = tmp_path / "dock.jsonl"
    first = arbornav.run_episode(Dock(), offline(record_cassette=cassette))
    assert cassette.stat().st_size > 0
    replay = arbornav.Planner(method="tree", backend="replay", cassette=cassette, seed=7)
    assert replay.backend == "replay"
    again = arbornav.run_episode(Dock(), replay)
    assert again.success and plan(again) == plan(first)


def test_replay_backend_without_the_answer_is_an_arbornav_error(tmp_path: Path) -> None:
    cassette = tmp_path / "other.jsonl"
    arbornav.run_episode(Dock(), offline(record_cassette=cassette))
    replay = arbornav.Planner(method="tree", backend="replay", cassette=cassette, seed=8)
    with pytest.raises(arbornav.ArbornavError):
        arbornav.run_episode(Dock(), replay)


def test_manual_backend_answered_by_a_python_thread(tmp_path: Path) -> None:
    """The planner waits on the manual backend with the GIL released: a Python thread answers."""
    cassette = tmp_path / "answers.jsonl"
    first = arbornav.run_episode(Dock(), offline(record_cassette=cassette))
    answers = [json.loads(line)["response"]["text"] for line in cassette.read_text().splitlines()]
    folder = tmp_path / "manual"
    done = threading.Event()

    def answer() -> None:
        n = 0
        while not done.is_set() and n < len(answers):
            requests = sorted(folder.glob("*.request.json")) if folder.exists() else []
            if len(requests) > n:
                stem = requests[n].name.removesuffix(".request.json")
                part = folder / f"{stem}.answer.part"
                part.write_text(answers[n])
                part.rename(folder / f"{stem}.answer.json")
                n += 1
            time.sleep(0.005)

    helper = threading.Thread(target=answer)
    helper.start()
    try:
        manual = arbornav.Planner(method="tree", backend="manual", manual_dir=folder, timeout_secs=30, seed=7)
        result = arbornav.run_episode(Dock(), manual)
    finally:
        done.set()
        helper.join()
    assert result.success and plan(result) == plan(first)
    assert result.summary.llm_calls == len(answers)


def test_openai_backend_key_from_the_environment_only(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ARBORNAV_MODEL", raising=False)
    with pytest.raises(arbornav.ArbornavError, match="no model: pass model or set ARBORNAV_MODEL"):
        arbornav.Planner(backend="openai")
    secret = "sk-test-never-printed-0123456789"
    monkeypatch.setenv("OPENAI_API_KEY", secret)
    # A closed local port: the model is unavailable, the episode is an error, the key appears nowhere.
    planner = arbornav.Planner(
        backend="openai", model="gpt-4o", base_url="http://127.0.0.1:9/v1", max_retries=0, timeout_secs=2
    )
    assert secret not in repr(planner)
    with pytest.raises(arbornav.ArbornavError) as raised:
        arbornav.run_episode(Dock(), planner)
    assert secret not in str(raised.value)


# ---- failures inside the user's environment --------------------------------------------------------------


class Failing(Dock):
    def __init__(self, where: str, after: int, exc: BaseException) -> None:
        super().__init__()
        self.where, self.after, self.exc, self.calls = where, after, exc, 0

    def observe(self) -> Observation:
        if self.where == "observe":
            self.calls += 1
            if self.calls > self.after:
                raise self.exc
        return super().observe()

    def execute(self, primitive: Primitive) -> SkillOutcome:
        if self.where == "execute":
            self.calls += 1
            if self.calls > self.after:
                raise self.exc
        return super().execute(primitive)


@pytest.mark.parametrize("where", ["execute", "observe"])
def test_exception_in_the_environment_ends_the_episode_cleanly(tmp_path: Path, where: str) -> None:
    mcap = tmp_path / f"{where}.mcap"
    result = arbornav.run_episode(Failing(where, 1, RuntimeError("motor 3 overheated")), offline(), record=mcap)
    assert not result.success
    assert result.summary.end_reason == f"environment failed: {where}() raised RuntimeError: motor 3 overheated"
    assert isinstance(result.error, RuntimeError) and str(result.error) == "motor 3 overheated"
    rec = arbornav.read_recording(mcap)
    assert rec.integrity == "complete"
    assert rec.summary is not None and rec.summary.end_reason == result.summary.end_reason


def test_keyboard_interrupt_in_the_environment_is_raised_after_closing_the_recording(tmp_path: Path) -> None:
    mcap = tmp_path / "interrupted.mcap"
    with pytest.raises(KeyboardInterrupt):
        arbornav.run_episode(Failing("execute", 0, KeyboardInterrupt()), offline(), record=mcap)
    assert arbornav.read_recording(mcap).integrity == "complete"


def test_wrong_return_type_ends_the_episode_naming_the_method() -> None:
    class Bad(Dock):
        def execute(self, primitive: Primitive) -> SkillOutcome:
            return "ok"  # type: ignore[return-value]

    result = arbornav.run_episode(Bad(), offline())
    assert not result.success
    assert "env.execute(primitive) must be an arbornav.SkillOutcome, got str" in result.summary.end_reason
    assert isinstance(result.error, TypeError)


# ---- wrong types in ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("build", "error", "field"),
    [
        (lambda: Observation(step="1", time_s=0.0, robot=RobotState(position_m=(0, 0, 0))), TypeError, "Observation.step"),
        (lambda: Observation(step=0, time_s=0.0, robot=(0, 0, 0)), TypeError, "Observation.robot"),
        (lambda: RobotState(position_m=(0.0, 1.0)), ValueError, "RobotState.position_m"),
        (lambda: RobotState(position_m=(0.0, 1.0, float("nan"))), ValueError, "RobotState.position_m[2]"),
        (
            lambda: PerceivedObject(id="b", kind="crate", size_m=(1, 1, 1), position_m=(0, 0, 0)),
            ValueError,
            "PerceivedObject.kind",
        ),
        (
            lambda: PerceivedObject(id="b", kind=ObjectKind.BOX, size_m="big", position_m=(0, 0, 0)),
            TypeError,
            "PerceivedObject.size_m",
        ),
        (lambda: SkillOutcome.failed("tired"), ValueError, "SkillOutcome.failure"),
        (lambda: SkillOutcome(duration_s=-1.0), ValueError, "SkillOutcome.duration_s"),
        (lambda: Primitive.push_to("box", "north"), TypeError, "Primitive.target"),
        (lambda: Target.beside("box", "up"), ValueError, "Target.side"),
        (lambda: RobotSpec(max_climb_m="0.25"), TypeError, "RobotSpec.max_climb_m"),
        (lambda: arbornav.Planner(k="3"), TypeError, "k"),
        (lambda: arbornav.Planner(k=0), ValueError, "k must be at least 1"),
        (lambda: arbornav.Planner(seed=-1), ValueError, "seed"),
        (lambda: arbornav.Planner(method="fly"), ValueError, "method"),
        (lambda: arbornav.Planner(backend="gpt"), ValueError, "backend"),
        (lambda: arbornav.Planner(aggregator="mean"), ValueError, "aggregator"),
        (lambda: arbornav.Planner(step_cost=2.0), ValueError, "step_cost must be within [0, 1]"),
        (lambda: arbornav.Planner(open_plans="all"), ValueError, "open_plans"),
        (lambda: arbornav.Planner(timeout_secs=0), ValueError, "timeout_secs"),
        (lambda: arbornav.Planner(structured="yaml"), ValueError, "structured"),
        (lambda: arbornav.Planner(prompts="v9"), ValueError, "v9"),
        (lambda: arbornav.Planner(backend="replay"), ValueError, "cassette"),
        (lambda: arbornav.run_episode(Dock(), "tree"), TypeError, "planner"),  # type: ignore[arg-type]
        (lambda: arbornav.run_episode(object(), offline()), TypeError, "task()"),  # type: ignore[arg-type]
        (lambda: arbornav.bench(["S1"], "tree"), TypeError, "methods"),
        (lambda: arbornav.bench(["S1"], ["tree"], runs=0), ValueError, "runs"),
        (lambda: arbornav.bench(["S1"], ["tree"], executor="magic"), ValueError, "executor"),
        (lambda: arbornav.SimWorld("S1").execute("walk"), TypeError, "primitive"),  # type: ignore[arg-type]
    ],
)
def test_wrong_types_and_values_name_the_field(build: Any, error: type[Exception], field: str) -> None:
    with pytest.raises(error) as raised:
        build()
    # PyO3 names a wrongly typed argument in a note ("while processing 'k'"), shown with the traceback.
    text = " ".join([str(raised.value), *getattr(raised.value, "__notes__", [])])
    assert field in text


def test_a_task_that_is_not_a_task_spec_is_a_type_error() -> None:
    class NoTask(Dock):
        def task(self) -> TaskSpec:
            return {"name": "dock"}  # type: ignore[return-value]

    with pytest.raises(TypeError, match=r"env.task\(\) must be an arbornav.TaskSpec, got dict"):
        arbornav.run_episode(NoTask(), offline())


def test_rust_errors_are_arbornav_errors(tmp_path: Path) -> None:
    with pytest.raises(arbornav.ArbornavError, match="S9"):
        arbornav.SimWorld("S9")
    with pytest.raises(FileNotFoundError):
        arbornav.read_recording(tmp_path / "missing.mcap")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file")
    with pytest.raises(arbornav.ArbornavError, match="junk.mcap"):
        arbornav.read_recording(junk)
    taken = tmp_path / "a-folder.mcap"
    taken.mkdir()
    with pytest.raises(arbornav.ArbornavError, match="cannot replace"):
        arbornav.run_episode(Dock(), offline(), record=taken)


def test_vocabulary_values() -> None:
    o = PerceivedObject(id="b", kind="box", size_m=[1, 1, 0.2], position_m=(1, 2, 0), movable="movable")
    assert o.kind is ObjectKind.BOX and o.movable is Movability.MOVABLE and o.size_m == (1.0, 1.0, 0.2)
    t = Target.beside("b", Side.WEST)
    assert Primitive._from_native(Primitive.push_to("b", t)._to_native()) == Primitive.push_to("b", t)
    assert SkillOutcome.failed(FailureReason.IMMOVABLE).ok is False


# ---- the benchmark -----------------------------------------------------------------------------------------


def test_bench_records_load_into_pandas(tmp_path: Path) -> None:
    records = arbornav.bench(["S1", "S2"], ["tree", "without_replan"], runs=2, out=tmp_path, jobs=2, record=True)
    assert len(records) == 8
    keys = set(records[0])
    assert {"scenario", "method", "run", "success", "plan_length", "cost_usd", "llm_calls", "mcap"} <= keys
    assert all(set(r) == keys for r in records)
    assert all(isinstance(v, (str, int, float, bool, type(None))) for r in records for v in r.values())
    assert (tmp_path / "episodes.jsonl").read_text().count("\n") == 8
    one = records[0]
    assert arbornav.read_recording(tmp_path / one["mcap"]).summary is not None
    # Deterministic: the same benchmark gives the same records (wall time aside).
    again = arbornav.bench(["S1", "S2"], ["tree", "without_replan"], runs=2, out=tmp_path / "again", jobs=1)
    strip = lambda rs: [{k: v for k, v in r.items() if k not in ("wall_time_s", "mcap")} for r in rs]  # noqa: E731
    assert strip(records) == strip(again)
    # Resuming a finished benchmark runs nothing and returns every record.
    assert strip(arbornav.bench(["S1", "S2"], ["tree", "without_replan"], runs=2, out=tmp_path, resume=True)) == strip(
        records
    )
    pandas = pytest.importorskip("pandas")
    frame = pandas.DataFrame(records)
    assert frame.shape == (8, len(keys))
    assert frame.groupby("method")["success"].mean().to_dict() == {
        m: sum(r["success"] for r in records if r["method"] == m) / 4 for m in ("tree", "without_replan")
    }


def test_bench_takes_planner_options_or_a_planner(tmp_path: Path) -> None:
    records = arbornav.bench(["S1"], ["tree"], runs=1, out=tmp_path / "a", k=2, prompts="v2")
    assert len(records) == 1
    with pytest.raises(TypeError, match="not both"):
        arbornav.bench(["S1"], ["tree"], runs=1, out=tmp_path / "b", planner=offline(), k=2)


def test_training_environments_are_a_submodule() -> None:
    from arbornav import training

    assert set(training.SKILLS) == {"walk_to", "push_to", "climb_onto"}
    env = training.SkillVecEnv("walk_to", 2, 0)
    assert env.reset().shape == (2, env.obs_dim)


def test_the_wheel_simulates_what_the_committed_policies_were_trained_on() -> None:
    """The binding has its own Cargo.lock: its simulator (Rapier's version included) must be the workspace's,
    the one the committed policies were trained on (crates/arbornav-skills/tests/fingerprint.rs checks the
    workspace side)."""
    from arbornav import training

    root = Path(__file__).resolve().parents[3]
    override_path = root / "policies" / "simulator-override.json"
    override = json.loads(override_path.read_text()).get("fingerprints", {}) if override_path.exists() else {}
    for skill in training.SKILLS:
        current = training.simulator_fingerprint(skill)
        assert current.startswith("sha256:") and len(current) == len("sha256:") + 16
        sidecar = json.loads((root / "policies" / f"{skill}.json").read_text())
        assert current in (sidecar["training"].get("simulator_fingerprint"), override.get(skill)), skill
    with pytest.raises(ValueError, match="unknown skill"):
        training.simulator_fingerprint("fly_to")
