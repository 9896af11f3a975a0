"""``./run study``: each option reaches the studies it describes; ``--quick`` and ``--render-only``
never start a full study.

The real ``run`` script is run from a folder that links this repository's ``studies/`` and
``.venv/`` beside a copy of the script and an old ``pyproject.toml`` (so its setup step installs
nothing), with ``--dry-run`` printing the commands instead of running them. The studies'
``--render-only`` is run for real on empty caches: it stops with rc 2 before any simulation.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def run_script(tmp_path_factory) -> Path:
    """A copy of ``run`` whose setup step finds the environment up to date."""
    if not (REPO / ".venv" / "bin" / "python").exists() or not (REPO / ".venv" / ".pus6-installed").exists():
        pytest.skip("no .venv set up by ./run setup in this repository")
    folder = tmp_path_factory.mktemp("run-script")
    shutil.copy2(REPO / "run", folder / "run")
    (folder / "pyproject.toml").write_text("# older than .venv/.pus6-installed: setup installs nothing\n")
    os.utime(folder / "pyproject.toml", (0, 0))
    for name in ("studies", ".venv"):
        (folder / name).symlink_to(REPO / name, target_is_directory=True)
    return folder / "run"


def _study(run_script: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PUS6_NO_APT="1")
    return subprocess.run(["bash", str(run_script), "study", *args], capture_output=True, text=True, env=env,
                          timeout=120, check=False)


def _commands(run_script: Path, *args: str) -> list[str]:
    completed = _study(run_script, "--dry-run", *args)
    assert completed.returncode == 0, completed.stderr
    return completed.stdout.splitlines()


def test_run_study_runs_every_study_in_turn(run_script):
    assert _commands(run_script) == [
        "python studies/control_study.py", "python studies/gait_study.py", "python studies/robustness_study.py",
        "python studies/sensing_study.py", "python studies/actuation_study.py", "python studies/risk_study.py",
        "python studies/assistance_study.py"]


def test_quick_runs_only_the_control_smoke_test(run_script):
    assert _commands(run_script, "--quick") == ["python studies/control_study.py --quick"]


def test_render_only_reaches_every_study(run_script):
    assert _commands(run_script, "--render-only") == [
        "python studies/control_study.py --render-only", "python studies/gait_study.py --render-only",
        "python studies/robustness_study.py --render-only", "python studies/sensing_study.py --render-only",
        "python studies/actuation_study.py --render-only", "python studies/risk_study.py --render-only",
        "python studies/assistance_study.py --render-only"]


def test_a_named_study_gets_every_option(run_script):
    assert _commands(run_script, "gait", "--duration", "3", "--workers", "1") == [
        "python studies/gait_study.py --duration 3 --workers 1"]


def test_an_option_without_a_study_name_is_refused_naming_it(run_script):
    completed = _study(run_script, "--duration", "3")
    assert completed.returncode == 2 and completed.stdout == ""
    assert "'--duration 3' needs a study name" in completed.stderr


def test_help_says_which_study_takes_which_option(run_script):
    completed = _study(run_script, "--help")
    assert completed.returncode == 0, completed.stderr
    text = completed.stdout
    assert "only the control study's smoke test" in text and "--dry-run" in text
    for study in ("control", "gait", "robustness", "sensing"):
        assert f"== ./run study {study} --help" in text
    assert text.count("--render-only") >= 5  # the usage and each study's own options


@pytest.mark.parametrize("study", ["gait", "robustness"])
def test_render_only_on_an_empty_cache_stops_before_simulating(tmp_path, study):
    cache, docs = tmp_path / "cache", tmp_path / "docs"
    completed = subprocess.run(
        [sys.executable, str(REPO / "studies" / f"{study}_study.py"), "--render-only", "--workers", "1",
         "--cache", str(cache), "--docs", str(docs)], capture_output=True, text=True, timeout=120, check=False)
    assert completed.returncode == 2, completed.stderr
    assert f"{study} study: error:" in completed.stderr and f"the cache {cache}" in completed.stderr
    assert f"./run study {study}" in completed.stderr
    assert "to simulate" not in completed.stderr and not docs.exists()


def test_control_render_only_rewrites_the_tables_from_the_saved_data(tmp_path):
    shutil.copy2(REPO / "docs" / "control-study.json", tmp_path / "control-study.json")
    completed = subprocess.run(
        [sys.executable, str(REPO / "studies" / "control_study.py"), "--render-only", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=120, check=False)
    assert completed.returncode == 0, completed.stderr
    for name in ("sampling.md", "comparison.md", "ablation.md"):
        assert "`./run study control --render-only`" in (tmp_path / name).read_text()
