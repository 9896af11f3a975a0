"""The risk study (docs/risk.md): how likely is a harmful excursion, a missed trip or an unnecessary
trip, over the faults and patients the robot will see? Monte Carlo over sessions of gait.

The hazards are the sweep files of ``studies/risk/`` (the ``pus6 sweep`` format, each also
runnable alone): encoder noise, a stuck encoder, a jump of counts, computation delay, an unknown
payload, the child's mass and a step of force, each drawn (seeded) on the three built-in gait
scenarios with the default supervisor and the files' workspace box. ``--sessions N`` takes the
first ``ceil(N / 21)`` draws of every file (3 gaits x 7 hazards; default 10,000). The sessions
run on a dask LocalCluster (:func:`pus6.sweeps.cluster.dask_client`, ``--workers``, default 2)
as an in-process map of :func:`risk_session.run_session`: the classification needs each run's
true pose over time and, for a tripped session, its counterfactual run, which a ``pus6 sweep``
row does not carry (docs/risk.md, "How it runs", compares the two). Every finished session is
journalled at once in ``--cache`` (default ``build/risk-study/sessions.jsonl``, :mod:`risk_journal`:
its first line the study's fingerprint, a session by hazard and point number); ``--resume`` runs
only the sessions not in it and refuses the journal of another study (other sweep files,
``--sessions``, duration, pus6 sources, ...), naming what differs. The report takes the sessions
in the order of the plan, so a resumed study reports what an uninterrupted one does.

Writes ``docs/risk-study.json`` (counts, intervals, timing, the nominal sessions, the worst cases),
the generated blocks of ``docs/risk.md`` and one scenario file per hazard's worst session into
``studies/risk-worst/`` (with ``--out DIR``: ``DIR/risk-worst/``), each reproducible with
``pus6 run FILE``. ``./run study risk --render-only`` rewrites the page from the JSON.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

STUDIES = Path(__file__).resolve().parent
ROOT = STUDIES.parent
sys.path.insert(0, str(ROOT))

import page_study
from risk_journal import ResumeRefused, fingerprint, open_journal
from risk_render import BLOCKS, render, summarise
from risk_session import OUTCOMES, SessionTask, outcomes, run_session

from pus6.safety import REASONS
from pus6.sweeps.cluster import dask_client
from pus6.sweeps.journal import Journal
from pus6.sweeps.points import resolved_points
from pus6.sweeps.spec import SweepSpec, load_sweep

HAZARDS_DIR = STUDIES / "risk"
#: The hazards: the sweep files of :data:`HAZARDS_DIR`, in the order of the report.
HAZARDS = ("noise", "stuck", "jump", "delay", "payload", "child-mass", "step")
#: The issue's target: sessions, in at most this wall time (s) on 2 cores.
TARGET_SESSIONS, TARGET_SECONDS = 10_000, 1200.0
DEFAULT_CACHE = ROOT / "build" / "risk-study"
WORST_FOLDER = "risk-worst"


def hazard_specs(sessions: int, duration: float | None, folder: Path = HAZARDS_DIR) -> dict[str, SweepSpec]:
    """The hazards' sweep files with ``ceil(sessions / points per draw)`` draws per random axis (the
    first draws of the files' seeded sequences) and, if given, sessions of ``duration`` (s)."""
    specs = {name: load_sweep(folder / f"{name}.toml") for name in HAZARDS}
    gaits = sum(math.prod(a.size for a in spec.axes if a.kind != "random") for spec in specs.values())
    draws = max(1, math.ceil(sessions / gaits))
    out = {}
    for name, spec in specs.items():
        axes = tuple(dataclasses.replace(a, samples=draws) if a.kind == "random" else a for a in spec.axes)
        overrides = spec.overrides if duration is None else {**spec.overrides, "duration": duration}
        out[name] = dataclasses.replace(spec, axes=axes, overrides=overrides)
    return out


def plan(specs: Mapping[str, SweepSpec]) -> list[SessionTask]:
    """Every session of the hazards ``specs``, hazard by hazard in point order.

    Raises
    ------
    ValueError
        If a point is not a valid scenario (the reader's message).
    """
    tasks = []
    for name, spec in specs.items():
        for point in resolved_points(spec, "in-process"):
            if point.error:
                raise ValueError(f"{spec.source}: point {point.point.index}: {point.error}")
            tasks.append(SessionTask(name, point.point.index, point.point_hash, point.point.values, point.scenario_toml))
    return tasks


def _add_path(path: str) -> None:
    """On a dask worker: make the study's modules importable (the tasks name :mod:`risk_session`)."""
    if path not in sys.path:
        sys.path.insert(0, path)


def _progress(log: Callable[[str], None], total: int, started: float) -> Callable[[int, int], None]:
    def report(done: int, tripped: int) -> None:
        elapsed = time.perf_counter() - started
        left = elapsed / done * (total - done) if done else math.nan
        log(f"  risk: {done}/{total} sessions, {tripped} tripped, {elapsed:.0f} s, ~{left:.0f} s left")
    return report


def execute(tasks: Sequence[SessionTask], journal: Journal, workers: int,
            log: Callable[[str], None]) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Run ``tasks`` on a LocalCluster of ``workers`` processes, journalling each record as it comes;
    the records (sessions that raised: ``{"key", "error"}``) and the run's timing."""
    from distributed import as_completed  # distributed: the cluster's client only

    started = time.perf_counter()
    records: list[dict[str, Any]] = []
    report = _progress(log, len(tasks), started)
    if tasks:
        with dask_client(None, workers, dashboard=None) as client:
            client.run(_add_path, str(STUDIES))
            futures = {client.submit(run_session, task, key=f"risk-{task.key}", pure=False): task for task in tasks}
            for future in as_completed(futures):
                try:
                    record = future.result()
                except Exception as exc:  # noqa: BLE001 - a session that raised is a record, not the end
                    record = {"key": futures[future].key, "error": f"{type(exc).__name__}: {exc}"}
                journal.append(record)
                records.append(record)
                report(len(records), sum(1 for r in records if r.get("tripped")))
    wall = time.perf_counter() - started
    done = [r for r in records if "error" not in r]
    simulated = sum(r["simulated_s"] for r in done)
    timing = {
        "sessions": len(done),
        "errors": len(records) - len(done),
        "counterfactuals": sum(1 for r in done if r["counterfactual"] is not None),
        "wall_s": wall,
        "session_wall_s": sum(r["wall_time_s"] for r in done),
        "simulated_s": simulated,
        "sessions_per_s": len(done) / wall if wall > 0 else 0.0,
        "realtime_factor": simulated / wall if wall > 0 else 0.0,
    }
    return records, timing


def _severity(record: Mapping[str, Any]) -> tuple[float, ...]:
    """How bad a session is: harmful before not, then the excursion (over 1 mm / 0.1 deg), the error
    over the harmful tracking limit; for harmless ones, the earlier trip first."""
    found = record["harm"]
    depth = max(max(found["excursion_depth"][:3]), max(found["excursion_depth"][3:]) / 0.1)
    trip = record["trip_time"] if record["tripped"] else math.inf
    return (float(found["harmful"]), depth, found["error_ratio"], -trip)


def _what(record: Mapping[str, Any]) -> str:
    found = record["harm"]
    parts = [f"trip ({record['trip_reason']}) at {record['trip_time']:.3f} s" if record["tripped"] else "no trip"]
    if found["excursion"]:
        depth = found["excursion_depth"]
        parts.append(f"beyond the box from {found['excursion_time']:.3f} s by up to {max(depth[:3]):.3g} mm, "
                     f"{max(depth[3:]):.3g}°")
    if found["beyond_limit"]:
        parts.append(f"beyond the tracking limit from {found['limit_time']:.3f} s ({found['error_ratio']:.2f}× the limit)")
    if found["failed"]:
        parts.append(f"stopped: {found['failure']}")
    if record["counterfactual"] is not None:
        parts.append("without the supervisor: " + ("harmful" if record["counterfactual"]["harmful"] else "harmless"))
    return "; ".join(parts)


def write_worst(records: Sequence[Mapping[str, Any]], tasks: Mapping[str, SessionTask], folder: Path) -> list[dict]:
    """Per hazard, the worst session that was harmful or tripped (:func:`_severity`) as a scenario
    file ``folder/<hazard>.toml`` (its outcome in the comments); what each file holds."""
    folder.mkdir(parents=True, exist_ok=True)
    cases = []
    for hazard in HAZARDS:
        bad = [r for r in records if r["hazard"] == hazard and (r["harm"]["harmful"] or r["tripped"])]
        if not bad:
            continue
        worst = max(bad, key=_severity)
        flags = outcomes(worst)
        path = folder / f"{hazard}.toml"
        draw = ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}" for k, v in worst["values"].items())
        named = ", ".join(name for name in OUTCOMES if flags[name]) or "none"
        header = [f"# Risk study (docs/risk.md): the worst {hazard} session, {worst['key']}: {draw}",
                  f"# outcomes: {named}", f"# {_what(worst)}",
                  f"# reproduce: pus6 run {path.name} (the counterfactual: the same without [supervisor])"]
        path.write_text("\n".join(header) + "\n" + tasks[worst["key"]].scenario_toml)
        cases.append({"hazard": hazard, "file": f"{folder.name}/{path.name}", "key": worst["key"], "values": draw,
                      "flags": flags, "outcomes": named, "what": _what(worst)})
    return cases


def baseline(specs: Mapping[str, SweepSpec]) -> list[dict[str, Any]]:
    """The nominal sessions (no hazard drawn): each gait scenario with the sweeps' overrides (the box,
    the duration), run in this process."""
    spec = next(iter(specs.values()))
    return [run_session(SessionTask("none", 0, "", {}, spec.base(gait).to_toml())) for gait in spec.scenarios]


@dataclasses.dataclass(frozen=True)
class Options:
    """The study's own options (besides those of :func:`page_study.build_parser`)."""

    sessions: int
    workers: int
    resume: bool
    cache: Path
    worst: Path
    command: str


def measure(options: Options, duration: float | None, log: Callable[[str], None]) -> dict[str, Any]:
    """The study's data (:data:`page_study.Measure`): plan, nominal sessions, the Monte Carlo, the worst cases."""
    specs = hazard_specs(options.sessions, duration)
    tasks = plan(specs)
    by_key = {task.key: task for task in tasks}
    duration_s = specs[HAZARDS[0]].base(specs[HAZARDS[0]].scenarios[0]).duration
    options.cache.mkdir(parents=True, exist_ok=True)
    journal_path = options.cache / "sessions.jsonl"
    journal, earlier = open_journal(journal_path, fingerprint(specs, tasks, options.sessions, duration_s), tasks,
                                    options.resume, log)
    done = {row["key"] for row in earlier}
    log(f"risk study: {len(tasks)} sessions in {len(specs)} hazards, {len(done)} already in {journal_path}")
    nominal = baseline(specs)
    records, timing = execute([t for t in tasks if t.key not in done], journal, options.workers, log)
    order = {task.key: number for number, task in enumerate(tasks)}
    sessions = sorted(earlier + [r for r in records if "error" not in r], key=lambda r: order[r["key"]])
    timing["resumed"] = len(earlier)
    return {
        "settings": {"command": options.command, "sessions_asked": options.sessions, "planned": len(tasks),
                     "workers": options.workers, "duration_s": duration_s, "hazards": list(HAZARDS),
                     "box": {key: specs[HAZARDS[0]].overrides[f"supervisor.{key}"] for key in ("pose_min", "pose_max")},
                     "target_sessions": TARGET_SESSIONS, "target_seconds": TARGET_SECONDS},
        "reasons": list(REASONS.values()),
        "timing": timing,
        "errors": [r for r in records if "error" in r],
        "summary": summarise(sessions, HAZARDS),
        "baseline": nominal,
        "worst": write_worst(sessions, by_key, options.worst),
    }


def build_study(options: Options | None) -> page_study.PageStudy:
    """The page study, measuring with ``options`` (None: only to render or to parse)."""

    def measured(duration: float | None, log: Callable[[str], None]) -> dict[str, Any]:
        if options is None:
            raise RuntimeError("the risk study measures only with its options (main)")
        return measure(options, duration, log)

    return page_study.PageStudy(
        name="risk",
        page="risk.md",
        data_file="risk-study.json",
        blocks=BLOCKS,
        measure=measured,
        render=render,
        description="Monte Carlo over faults and patients on the gait scenarios with the default supervisor: "
        "--sessions N (default 10,000; 21 per draw), --workers W (default 2), --resume (run only the sessions "
        "not in the journal of --cache DIR, default build/risk-study; a journal of another study is refused).",
        duration_help="10 s (a session)",
    )


def _options(argv: Sequence[str]) -> tuple[Options, list[str]]:
    """The study's own options from ``argv`` and the rest (for :func:`page_study.main`)."""
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--sessions", type=int, default=TARGET_SESSIONS)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--cache", type=Path, default=DEFAULT_CACHE)
    ours, rest = parser.parse_known_args(argv)
    if ours.sessions < 1 or ours.workers < 1:
        raise SystemExit(f"risk study: error: --sessions and --workers must be at least 1, got {ours.sessions}, "
                         f"{ours.workers}")
    out = page_study.build_parser(build_study(None)).parse_known_args(rest)[0].out
    worst = STUDIES / WORST_FOLDER if out is None else out / WORST_FOLDER
    command = " ".join(["./run study risk", *argv])
    return Options(ours.sessions, ours.workers, ours.resume, ours.cache, worst, command), rest


def main(argv: Sequence[str] | None = None) -> int:
    """``./run study risk [options]`` (module docstring); the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(arg in ("-h", "--help") for arg in argv):
        page_study.build_parser(build_study(None)).print_help()
        print("\nrisk options: --sessions N, --workers W, --resume, --cache DIR (see the description)")
        return 0
    options, rest = _options(argv)
    try:
        return page_study.main(build_study(options), rest)
    except ResumeRefused as exc:
        print(f"risk study: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
