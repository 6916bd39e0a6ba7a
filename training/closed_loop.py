"""Closed-loop check of trained skill policies: the physics benchmark with them, and their acceptance.

The per-skill evaluation of train.py runs each skill alone in its training scenes; what the benchmark asks of
the skills (pushes that end against a corner, climbs from beside a platform, walks docked to a box face) is
only measured by running the benchmark. This script, the last step of training/train_all.sh:

1. completes the run folder with the committed policies of any skill it does not hold;
2. runs `arbornav bench --executor physics` (S1-S4, every method, 10 runs, seed 0) with the run's policies
   (`ARBORNAV_POLICIES`), and writes the table into each of the run's sidecars (`evaluation.closed_loop`);
3. finds the closed-loop result of the policies it would replace: from their sidecars when they were measured
   on the current simulator (same fingerprint), otherwise by running the same benchmark with them;
4. accepts the run (copies its files into the policies folder) only if the full method (Ours, `tree`) reaches
   at least as many goals on every scene as the policies it replaces (`--accept always` copies anyway,
   `--accept never` only measures);
5. writes the run's row into the per-seed table of training/README.md (between the closed-loop markers).

    python training/closed_loop.py --run DIR [--policies policies] [--accept if-better|never|always]
                                   [--suite standard [--suite-runs 1]]
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SKILLS = ["walk_to", "push_to", "climb_onto"]
SCENES = ["S1", "S2", "S3", "S4"]
METHODS = ["without_replan", "step_based", "failure_based", "cognition_based", "tree"]
OURS = "tree"
README = ROOT / "training" / "README.md"
BEGIN = "<!-- closed-loop table: written by training/closed_loop.py -->"
END = "<!-- end of closed-loop table -->"


def arbornav_binary(given: str | None) -> Path:
    """The arbornav binary: --binary, $ARBORNAV_BIN, or a release build of this checkout."""
    if given or os.environ.get("ARBORNAV_BIN"):
        return Path(given or os.environ["ARBORNAV_BIN"]).resolve()
    env = {k: v for k, v in os.environ.items() if k != "CARGO_TARGET_DIR"}
    subprocess.run(["cargo", "build", "--release", "--locked", "-q", "-p", "arbornav"], cwd=ROOT, env=env, check=True)
    return ROOT / "target" / "release" / "arbornav"


def fingerprints() -> dict[str, str]:
    """Per skill, the fingerprint of the current simulator (arbornav.training, the binding just built)."""
    from arbornav import training

    return {skill: training.simulator_fingerprint(skill) for skill in SKILLS}


def sidecar(folder: Path, skill: str) -> dict:
    return json.loads((folder / f"{skill}.json").read_text())


def complete_run(run: Path, policies: Path) -> list[str]:
    """Copies the committed policy of each skill the run does not hold; returns the skills copied."""
    taken = []
    for skill in SKILLS:
        if not (run / f"{skill}.json").exists():
            for ext in ("json", "onnx"):
                shutil.copy2(policies / f"{skill}.{ext}", run / f"{skill}.{ext}")
            taken.append(skill)
    return taken


def run_bench(binary: Path, folder: Path, out: Path, args: list[str]) -> tuple[datetime.datetime, float]:
    """`arbornav bench --executor physics --seed 0 ARGS` with the policies in `folder`, into a fresh `out`;
    returns when it started and its wall time in seconds."""
    if out.exists():
        shutil.rmtree(out)
    cmd = [str(binary), "bench", "--executor", "physics", "--seed", "0", *args, "--out", str(out), "-q", "--no-report"]
    env = dict(os.environ, ARBORNAV_POLICIES=str(folder.resolve()))
    started = datetime.datetime.now(datetime.timezone.utc)
    subprocess.run(cmd, cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL)
    return started, (datetime.datetime.now(datetime.timezone.utc) - started).total_seconds()


def bench(binary: Path, folder: Path, out: Path, runs: int) -> dict:
    """Runs the physics benchmark with the policies in `folder`; returns the closed-loop record."""
    started, wall = run_bench(binary, folder, out, ["--runs", str(runs)])
    table: dict[str, dict[str, int]] = {m: {s: 0 for s in SCENES} for m in METHODS}
    failures: list[dict] = []
    for line in (out / "episodes.jsonl").read_text().splitlines():
        e = json.loads(line)
        s = e["summary"]
        if s["success"]:
            table[e["method"]][e["scenario"]] += 1
        elif e["method"] == OURS:
            failures.append({"scenario": e["scenario"], "run": e["run"], "end_reason": s.get("end_reason", "")})
    failures.sort(key=lambda f: (f["scenario"], f["run"]))
    return {
        "command": f"ARBORNAV_POLICIES=<folder> arbornav bench --executor physics --runs {runs} --seed 0",
        "runs": runs,
        "successes": table,
        "ours": {s: table[OURS][s] for s in SCENES},
        "ours_failures": failures,
        "wall_s": round(wall, 1),
        "date": started.strftime("%Y-%m-%d %H:%M UTC"),
    }


def suite_bench(binary: Path, folder: Path, out: Path, suite: str, runs: int) -> dict:
    """The full method on a generated suite with the policies in `folder`: goals reached by level, over the
    episodes of scenes with a proven optimum."""
    import tomllib

    index_dir = ROOT / "assets" / "suites" / suite
    index = tomllib.loads((index_dir / "suite.toml").read_text())
    level_of: dict[str, int] = {}
    # Solvable as the benchmark's table counts them: scenes with a proven optimum (an unproven scene may
    # be infeasible).
    for scene in index["scenes"]:
        if scene.get("reference") == "optimum":
            name = tomllib.loads((index_dir / scene["file"]).read_text())["name"]
            level_of[name] = scene["level"]
    _, wall = run_bench(binary, folder, out, ["--suite", suite, "--methods", OURS, "--runs", str(runs)])
    by_level: dict[int, list[int]] = {}
    for line in (out / "episodes.jsonl").read_text().splitlines():
        e = json.loads(line)
        level = level_of.get(e["scenario"])
        if level is not None:
            hit = by_level.setdefault(level, [0, 0])
            hit[0] += int(e["summary"]["success"])
            hit[1] += 1
    reached = sum(h[0] for h in by_level.values())
    total = sum(h[1] for h in by_level.values())
    return {
        "suite": suite,
        "runs": runs,
        "solvable_reached": f"{reached}/{total}",
        "by_level": {f"L{k}": f"{v[0]}/{v[1]}" for k, v in sorted(by_level.items())},
        "wall_s": round(wall, 1),
    }


def write_closed_loop(folder: Path, record: dict) -> None:
    for skill in SKILLS:
        path = folder / f"{skill}.json"
        data = json.loads(path.read_text())
        data["evaluation"]["closed_loop"] = record
        path.write_text(json.dumps(data, indent=2) + "\n")


def baseline(binary: Path, policies: Path, run: Path, current: str, runs: int) -> dict:
    """The closed-loop record of the policies that would be replaced, on the current simulator."""
    records = [sidecar(policies, s)["evaluation"].get("closed_loop") for s in SKILLS]
    first = records[0]
    if first and all(r == first for r in records) and first.get("simulator_fingerprint") == current and first.get("runs") == runs:
        return first
    print(f"closed_loop: measuring the policies in {policies} on the current simulator", flush=True)
    record = bench(binary, policies, run / "closed-loop-baseline", runs)
    record["simulator_fingerprint"] = current
    return record


def cell(n: int, runs: int) -> str:
    return f"{n}/{runs}" if n >= runs - 1 else f"**{n}/{runs}**"


def readme_row(label: str, record: dict, run_sidecars: dict[str, dict] | None, verdict: str) -> str:
    runs = record["runs"]
    ours = " | ".join(cell(record["ours"][s], runs) for s in SCENES)
    if run_sidecars:
        evals = " / ".join(f"{run_sidecars[s]['evaluation'].get('tract_success_rate', run_sidecars[s]['evaluation']['success_rate']):.3f}" for s in SKILLS)
    else:
        evals = "—"
    suite = record.get("suite")
    suite_cell = f"{suite['suite']}: {suite['solvable_reached']} ({suite['runs']} run)" if suite else "—"
    fp = record["simulator_fingerprint"]
    sim = " ".join(f"`{fp[s][len('sha256:'):][:8]}`" for s in SKILLS)
    return f"| {label} | {ours} | {suite_cell} | {evals} | {sim} | {record['date']} | {verdict} |"


def update_readme(rows: dict[str, str]) -> None:
    """Replaces (or adds) rows of the per-seed table, keyed by their first cell; keeps the other rows."""
    text = README.read_text()
    header = [
        "| policies | S1 | S2 | S3 | S4 | suite (full method, solvable scenes) | skill eval walk / push / climb (tract) | simulator (walk push climb) | measured | verdict |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    existing: dict[str, str] = {}
    if BEGIN in text and END in text:
        before, rest = text.split(BEGIN, 1)
        body, after = rest.split(END, 1)
        for line in body.strip().splitlines():
            if line.startswith("| ") and not line.startswith("| policies") and not line.startswith("|---"):
                existing[line.split("|")[1].strip()] = line
    else:
        before, after = text.rstrip() + "\n\n", "\n"
    existing.update(rows)
    body = "\n".join(header + [existing[k] for k in sorted(existing)])
    README.write_text(f"{before}{BEGIN}\n{body}\n{END}{after}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", type=Path, required=True, help="folder with the newly trained policies")
    parser.add_argument("--policies", type=Path, default=ROOT / "policies", help="the policies a run would replace")
    parser.add_argument("--accept", choices=["if-better", "never", "always"], default="if-better")
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--suite", help="also run the full method on this generated suite (recorded, not a criterion)")
    parser.add_argument("--suite-runs", type=int, default=1)
    parser.add_argument("--binary", help="the arbornav binary (default: $ARBORNAV_BIN or a release build)")
    args = parser.parse_args()

    run, policies = args.run.resolve(), args.policies.resolve()
    taken = complete_run(run, policies)
    binary = arbornav_binary(args.binary)
    current = fingerprints()
    sidecars = {s: sidecar(run, s) for s in SKILLS}
    for skill, data in sidecars.items():
        trained_on = data["training"].get("simulator_fingerprint")
        if trained_on != current[skill]:
            print(f"closed_loop: {skill} was trained on simulator {trained_on}, the current one is {current[skill]}", file=sys.stderr)
            if args.accept != "never":
                return 2
    seeds = sorted({sidecars[s]["training"]["seed"] for s in SKILLS if s not in taken})

    print(f"closed_loop: physics benchmark with {run} ({', '.join(taken) or 'no skills'} taken from {policies})", flush=True)
    record = bench(binary, run, run / "closed-loop", args.runs)
    record["simulator_fingerprint"] = current
    record["taken_from_committed"] = taken
    if args.suite:
        print(f"closed_loop: suite {args.suite}, {args.suite_runs} run(s), full method", flush=True)
        record["suite"] = suite_bench(binary, run, run / "closed-loop-suite", args.suite, args.suite_runs)
        print(f"closed_loop: suite {record['suite']}", flush=True)
    write_closed_loop(run, record)
    recorded = [sidecar(policies, s)["evaluation"].get("closed_loop") for s in SKILLS]
    old = baseline(binary, policies, run, current, args.runs)
    measured_baseline = old not in recorded

    worse = [s for s in SCENES if record["ours"][s] < old["ours"][s]]
    print(f"closed_loop: Ours, new  {record['ours']}  ({record['wall_s']} s)")
    print(f"closed_loop: Ours, old  {old['ours']}")
    for f in record["ours_failures"]:
        print(f"closed_loop:   new fails {f['scenario']} run {f['run']}: {f['end_reason']}")
    if args.accept == "never":
        verdict = "measured only"
    elif worse and args.accept == "if-better":
        verdict = f"rejected (worse on {', '.join(worse)})"
    else:
        verdict = "accepted" if not worse else f"accepted by --accept always (worse on {', '.join(worse)})"
        for skill in SKILLS:
            for ext in ("json", "onnx"):
                shutil.copy2(run / f"{skill}.{ext}", policies / f"{skill}.{ext}")
    print(f"closed_loop: {verdict}")

    label = "seed " + ",".join(str(s) for s in seeds) if seeds else "no new skill"
    if taken:
        label += f" (+ committed {', '.join(taken)})"
    rows = {label: readme_row(label, record, sidecars, verdict)}
    if measured_baseline:
        rows["previous policies, re-measured"] = readme_row("previous policies, re-measured", old, None, "baseline")
    update_readme(rows)
    return 0 if verdict.startswith("accepted") or args.accept == "never" else 3


if __name__ == "__main__":
    sys.exit(main())
