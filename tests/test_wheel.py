"""The wheel and the sdist (issue 25): what they hold, and an installed wheel at work.

The tree's files (``git ls-files``: tracked and new, not ignored) are copied to a temporary
folder and built there with ``python -m build --no-isolation`` (no network): an sdist, a wheel
built from that sdist, and a wheel built from the tree directly. The wheel is installed into a
fresh venv outside the repository with ``pip install --no-deps --no-index``; its dependencies
come from this test environment's site-packages through a ``.pth`` file holding that folder as a
plain path (a plain path runs none of that folder's own ``.pth`` files, so the editable install
of the repository stays out: every test checks that pus6 is imported from the venv). The
commands run from an empty folder, with the numba and pus6 caches in temporary folders.

The tests check the wheel's contents and metadata, the sdist, ``pus6 --version``, ``pus6 run``,
``pus6 view --export``, the ``pus6 fmu`` plugin's options, ``pus6 fmu build --kind native``,
``pus6 fmu check`` and a 1-s closed loop of those FMUs with fmpy (about 85 s in all). The commands
that simulate in-process run with numba turned off (``NUMBA_DISABLE_JIT=1``, so ``loop = "auto"``
runs the Python loop): a fresh install would otherwise compile every kernel first (90 s), which the
rest of the suite covers from the repository.
"""

from __future__ import annotations

import email.parser
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tarfile
import zipfile
from pathlib import Path

import pytest

import pus6

REPO = Path(__file__).resolve().parent.parent
WHEEL = f"pus6-{pus6.__version__}-py3-none-any.whl"
SDIST = f"pus6-{pus6.__version__}.tar.gz"
DIST_INFO = f"pus6-{pus6.__version__}.dist-info"


def _tree_files() -> list[str]:
    """The tree's files as git sees them (tracked and new, not ignored), those present."""
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("the wheel test copies the git tree: git or the repository's .git is missing")
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=REPO,
                            capture_output=True, check=True).stdout.decode().split("\0")
    return sorted(name for name in listed if name and (REPO / name).is_file())


def _build(args: list[str], log: list[str], cwd: Path) -> None:
    """``python -m build`` in ``cwd`` (not the repository, whose build/ folder would be a package ``build``)."""
    completed = subprocess.run([sys.executable, "-m", "build", "--no-isolation", *args], cwd=cwd,
                               check=False, capture_output=True, text=True, timeout=300)
    log.append(completed.stdout + completed.stderr)
    assert completed.returncode == 0, completed.stdout[-3000:] + completed.stderr[-3000:]


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> dict:
    """Build the sdist, the wheel from the sdist and the wheel from the tree; their paths, the
    tree's file list and the builds' output."""
    root = tmp_path_factory.mktemp("wheel")
    files = _tree_files()
    for name in files:
        (root / "tree" / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / name, root / "tree" / name)
    log: list[str] = []
    _build(["--outdir", str(root / "dist"), str(root / "tree")], log, root)  # the sdist, then a wheel from it
    _build(["--wheel", "--outdir", str(root / "direct"), str(root / "tree")], log, root)
    return {"wheel": root / "dist" / WHEEL, "sdist": root / "dist" / SDIST, "direct": root / "direct" / WHEEL,
            "files": files, "log": "\n".join(log), "root": root}


def _names(wheel: Path) -> set[str]:
    with zipfile.ZipFile(wheel) as archive:
        return set(archive.namelist())


def test_the_wheel_holds_every_file_of_the_packages_the_meshes_and_the_licence(dist):
    names = _names(dist["wheel"])
    tree = dist["files"]
    # Every file of the packages' folders, the meshes where viewer.manifest looks for them (viewer/meshes).
    packaged = {("viewer/" + n if n.startswith("meshes/") else n) for n in tree
                if n.split("/")[0] in ("pus6", "viewer", "fmu_src", "meshes")}
    missing = sorted(packaged - names)
    assert not missing, ("not in the wheel (add the package to [tool.setuptools] packages, the data "
                         f"to [tool.setuptools.package-data]): {missing}")
    assert {"viewer/meshes/manifest.toml", "viewer/meshes/platform.stl", "fmu_src/native/fmi2_layer.c",
            "fmu_src/native/model_plant.c", "fmu_src/native/build.py", "fmu_src/plant.py", "fmu_src/build.py",
            "pus6/scenario/builtin/paper-case1.toml", "pus6/inputs/data/schwartz2008_pelvis.csv"} <= packaged
    assert {n.split("/")[0] for n in names} == {"pus6", "viewer", "fmu_src", DIST_INFO}
    assert not [n for n in names if "__pycache__" in n or n.endswith((".pyc", ".nbi", ".nbc", ".so"))]
    with zipfile.ZipFile(dist["wheel"]) as archive:
        assert archive.read(f"{DIST_INFO}/licenses/LICENSE") == (REPO / "LICENSE").read_bytes()
        metadata = email.parser.Parser().parsestr(archive.read(f"{DIST_INFO}/METADATA").decode())
        entry_points = archive.read(f"{DIST_INFO}/entry_points.txt").decode()
    assert metadata["Version"] == pus6.__version__
    assert metadata["License-Expression"] == "MIT" and metadata["License-File"] == "LICENSE"
    assert "FMU" in metadata["Keywords"].split(",")
    assert "Topic :: Scientific/Engineering" in metadata.get_all("Classifier")
    assert metadata.get_all("Project-URL") == [
        "Paper (Niu et al., Electronics 2025, 14, 1111), https://doi.org/10.3390/electronics14061111"]
    assert "fmu = fmu_src.cli:register" in entry_points and "viewer = viewer.cli:register" in entry_points


def test_the_sdist_builds_the_same_wheel_and_leaves_the_test_suite_out(dist):
    assert _names(dist["wheel"]) == _names(dist["direct"])
    with tarfile.open(dist["sdist"]) as archive:
        names = {n.split("/", 1)[1] for n in archive.getnames() if "/" in n}
    assert {"LICENSE", "README.md", "pyproject.toml", "meshes/manifest.toml", "fmu_src/native/fmi2_layer.c"} <= names
    assert not [n for n in names if n.startswith("tests/")]


def test_building_prints_no_setuptools_deprecation(dist):
    assert "deprecat" not in dist["log"].lower(), [line for line in dist["log"].splitlines() if "eprecat" in line]


@pytest.fixture(scope="module")
def installed(dist) -> dict:
    """A fresh venv holding the wheel, the environment to run its commands in and an empty folder."""
    root = dist["root"]
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet", "--no-deps",
                    "--no-index", str(dist["wheel"])], check=True, timeout=300)
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    ours = dict.fromkeys(sysconfig.get_paths()[key] for key in ("purelib", "platlib"))
    (Path(site) / "_pus6_test_dependencies.pth").write_text("".join(f"{path}\n" for path in ours))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.update(NUMBA_CACHE_DIR=str(root / "numba-cache"), PUS6_CACHE_DIR=str(root / "pus6-cache"),
               PYTHONNOUSERSITE="1", MPLBACKEND="Agg")
    work = root / "empty"
    work.mkdir()
    return {"venv": venv, "python": python, "pus6": venv / "bin" / "pus6", "env": env, "work": work}


def _run(installed: dict, *args: str, timeout: float = 600, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(a) for a in args], check=False, cwd=installed["work"],
                          env={**installed["env"], **env}, capture_output=True, text=True, timeout=timeout)


def _ok(completed: subprocess.CompletedProcess) -> str:
    assert completed.returncode == 0, completed.stdout[-3000:] + completed.stderr[-3000:]
    return completed.stdout


def test_the_installed_package_is_the_venvs_own(installed):
    program = ("import pus6, viewer.manifest, fmu_src.native.build as native\n"
               "print(pus6.__file__, viewer.manifest.DEFAULT_MANIFEST, native.HERE, sep='\\n')")
    paths = _ok(_run(installed, installed["python"], "-c", program)).split()
    venv = installed["venv"].resolve()
    assert all(Path(p).resolve().is_relative_to(venv) for p in paths), paths
    assert Path(paths[1]).is_file() and Path(paths[1]).parent.name == "meshes"
    assert _ok(_run(installed, installed["pus6"], "--version")).strip() == f"pus6 {pus6.__version__}"


def test_the_installed_pus6_runs_a_builtin_scenario_and_exports_its_view(installed):
    """Numba off: ``loop = "auto"`` runs the Python loop, without the 90-s compile of a fresh install."""
    _ok(_run(installed, installed["pus6"], "run", "paper-case1", "--duration", "1", "--out", "r1",
             NUMBA_DISABLE_JIT="1"))
    rows = (installed["work"] / "r1" / "timeseries.csv").read_text().splitlines()
    assert len(rows) == 1 + 1001
    assert json.loads((installed["work"] / "r1" / "metrics.json").read_text())["loop"] == "python"
    out = _ok(_run(installed, installed["pus6"], "view", "r1", "--export", "r1.html"))
    assert "wrote r1.html" in out
    assert (installed["work"] / "r1.html").stat().st_size > 100_000  # the meshes and the recording inside


def test_the_installed_fmu_command_builds_fmi_3_of_the_native_kind_only(installed):
    listing = _ok(_run(installed, installed["pus6"], "fmu", "--help"))
    assert "build" in listing and "check" in listing
    refused = _run(installed, installed["pus6"], "fmu", "build", "--fmi", "3")  # the default kind is python
    assert refused.returncode != 0
    assert "FMI 3.0 FMUs are built of the native kind only (--kind native --fmi 3)" in refused.stderr
    assert not (installed["work"] / "build").exists()


FMPY_LOOP = """
import sys
from pathlib import Path
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import Parameter, ParameterSet
from fmu_src.build import LOOP_REFERENCE, SSP_PARAMETERS
from pus6.fmi.loop_check import check_loop_result

folder = Path(sys.argv[1])
parameters = ParameterSet(name="paper-case1", parameters=[
    Parameter(name=f"{role}.{name}", type="Integer" if isinstance(value, int) else "Real", value=str(value))
    for role, table in SSP_PARAMETERS.items() for name, value in table.items()])
result = simulate_ssp(str(folder / "pus6_loop.ssp"), stop_time=1.0, step_size=1e-3, parameter_set=parameters)
check_loop_result(result, folder / LOOP_REFERENCE, lag=1)
print(len(result), max(abs(v) for v in result["plant.x[5]"]))
"""


def test_the_installed_wheel_builds_its_native_fmus_and_fmpy_runs_their_loop(installed):
    """From the empty folder: ``pus6 fmu build --kind native``, ``pus6 fmu check`` and 1 s of the SSP's
    loop in fmpy, checked against the reference result the build wrote (the in-process run of the
    same case, here with numba off)."""
    _ok(_run(installed, installed["pus6"], "fmu", "build", "--kind", "native", "--out", "fmus",
             NUMBA_DISABLE_JIT="1"))
    folder = installed["work"] / "fmus"
    assert {"Pus6Plant.fmu", "Pus6Controller.fmu", "Pus6Scenario.fmu", "pus6_loop.ssp"} <= {
        p.name for p in folder.iterdir()}
    assert _ok(_run(installed, installed["pus6"], "fmu", "check", "fmus")).count("no problems") == 3
    rows, peak = _ok(_run(installed, installed["python"], "-c", FMPY_LOOP, folder)).split()
    assert int(rows) == 1000 and float(peak) > 1e-3  # fmpy's rows of 1 s at 1 ms; the loop moved


def test_pus6_version_is_the_installed_distributions(monkeypatch, capsys):
    """``pus6 --version`` prints the version of the installed metadata, or the package's own marked
    as not installed."""
    import importlib
    from importlib.metadata import PackageNotFoundError

    cli = importlib.import_module("pus6.cli.main")
    monkeypatch.setattr(cli, "version", lambda name: {"pus6": "9.8.7"}[name])
    with pytest.raises(SystemExit):
        cli.main(["--version"])
    assert capsys.readouterr().out.strip() == "pus6 9.8.7"

    def not_installed(name: str) -> str:
        raise PackageNotFoundError(name)

    monkeypatch.setattr(cli, "version", not_installed)
    assert cli.installed_version() == f"{pus6.__version__} (not installed)"
