"""Fresh machines: ``./run setup`` and the tests that need Debian packages.

``./run setup`` installs the packages of ``conftest.SYSTEM_PACKAGES`` when it can (root with
apt-get) and says which are missing when it cannot; a test that needs a missing package skips
with a one-line reason naming it. Absence is simulated: ``$PUS6_TEST_ABSENT`` for the tests,
a stand-in ``dpkg-query`` on ``PATH`` for the setup script.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ABSENT_PACKAGES_ENV, SYSTEM_PACKAGES, missing_system_package

REPO = Path(__file__).resolve().parent.parent


def _run_setup_packages() -> list[str]:
    """The package list of the ``run`` script (``SYSTEM_PACKAGES=(...)``)."""
    match = re.search(r"^SYSTEM_PACKAGES=\(([^)]*)\)", (REPO / "run").read_text(), flags=re.MULTILINE)
    assert match, "run defines no SYSTEM_PACKAGES"
    return match.group(1).split()


def test_the_setup_script_installs_every_package_the_tests_need():
    assert sorted(_run_setup_packages()) == sorted(SYSTEM_PACKAGES)


@pytest.mark.parametrize("package", sorted(SYSTEM_PACKAGES))
def test_an_absent_package_gives_a_one_line_reason_naming_it(monkeypatch, package):
    monkeypatch.setenv(ABSENT_PACKAGES_ENV, package)
    reason = missing_system_package(package)
    assert reason is not None and "\n" not in reason
    assert f"Debian package {package} " in reason
    assert SYSTEM_PACKAGES[package][1] in reason


def test_a_library_that_cannot_be_loaded_is_missing(monkeypatch):
    monkeypatch.setitem(SYSTEM_PACKAGES, "libtbb12", ("library", "libpus6-no-such-library.so.0"))
    monkeypatch.delenv(ABSENT_PACKAGES_ENV, raising=False)
    assert "libtbb12" in missing_system_package("libtbb12")


def test_a_present_program_is_not_missing(monkeypatch):
    monkeypatch.setitem(SYSTEM_PACKAGES, "valgrind", ("executable", sys.executable))
    monkeypatch.delenv(ABSENT_PACKAGES_ENV, raising=False)
    assert missing_system_package("valgrind") is None


def test_the_tests_that_need_absent_packages_skip_and_name_them():
    """The real ecos and browser tests, collected on a machine without libtbb12 and chromium."""
    env = dict(os.environ, **{ABSENT_PACKAGES_ENV: "libtbb12,chromium"})
    completed = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider",
         "tests/test_fmu.py::test_ecos_runs_the_ssp_and_matches_our_jacobi_master",
         "tests/test_viewer_browser.py"],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=300,
    )
    assert completed.returncode == 0, completed.stdout[-3000:] + completed.stderr[-3000:]
    skipped = [line for line in completed.stdout.splitlines() if line.startswith("SKIPPED")]
    assert any("test_fmu.py" in line and "Debian package libtbb12" in line for line in skipped), skipped
    assert any("test_viewer_browser.py" in line and "Debian package chromium" in line for line in skipped), skipped
    assert re.search(r"\d+ skipped", completed.stdout) and " passed" not in completed.stdout


def _fake_dpkg_query(folder: Path, installed: set[str]) -> dict[str, str]:
    """A ``dpkg-query`` that knows only ``installed``; returns the environment that uses it."""
    script = folder / "dpkg-query"
    cases = " ".join(sorted(installed)) or "-"
    script.write_text(
        "#!/bin/sh\n"
        '# dpkg-query -W -f=FORMAT PACKAGE\n'
        f'for p in {cases}; do [ "$p" = "$3" ] && {{ printf "install ok installed"; exit 0; }}; done\n'
        "exit 1\n"
    )
    script.chmod(0o755)
    return dict(os.environ, PATH=f"{folder}{os.pathsep}{os.environ['PATH']}", PUS6_NO_APT="1")


def _setup(env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(REPO / "run"), "setup"], env=env, capture_output=True, text=True,
                          timeout=600)


def test_setup_names_the_missing_packages_and_goes_on(tmp_path):
    env = _fake_dpkg_query(tmp_path, set(SYSTEM_PACKAGES) - {"libtbb12", "wine64"})
    completed = _setup(env)
    assert completed.returncode == 0, completed.stderr
    notes = [line for line in completed.stderr.splitlines() if "not installed" in line]
    assert len(notes) == 1, completed.stderr
    assert "libtbb12 wine64" in notes[0] and "skipped" in notes[0]
    assert "chromium" not in notes[0]


def test_setup_is_silent_about_packages_when_all_are_installed(tmp_path):
    completed = _setup(_fake_dpkg_query(tmp_path, set(SYSTEM_PACKAGES)))
    assert completed.returncode == 0, completed.stderr
    assert "Debian" not in completed.stderr and "not installed" not in completed.stderr
