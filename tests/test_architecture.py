"""The house: pus6's layers hold (import-linter), no circles, a short top level, short functions,
and imports inside functions only for optional heavy dependencies (docs/architecture.md)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: Trees whose functions and imports are checked.
SOURCES = ("pus6", "fmu_src", "viewer", "studies", "examples", "build_fmu.py")
#: Longest function body (lines, docstring excluded).
MAX_FUNCTION_LINES = 80
#: The closed loops, kept whole so that one sample reads top to bottom (they share their recording).
LONG_LOOPS = {"pus6/fmi/master.py::_master_loop"}
#: Optional or heavy dependencies that may be imported inside a function (the comment names which).
LAZY_DEPENDENCIES = {
    "casadi", "dask", "distributed", "fmpy", "imageio", "matplotlib", "playwright", "pyarrow", "pythonfmu",
    "rerun", "scipy", "trimesh", "viser",
}


def _python_files() -> list[Path]:
    files: list[Path] = []
    for name in SOURCES:
        path = ROOT / name
        files += [path] if path.suffix == ".py" else sorted(path.rglob("*.py"))
    return [f for f in files if "__pycache__" not in f.parts]


def _functions(tree: ast.AST):
    return [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]


def _body_lines(function: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    lines = function.end_lineno - function.lineno + 1
    first = function.body[0]
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
        lines -= first.end_lineno - first.lineno + 1
    return lines


def test_import_linter_contracts_are_kept():
    """The layers, "pus6 never imports viewer or fmu_src" and "no circles" of pyproject.toml."""
    script = Path(sys.executable).with_name("lint-imports")
    if not script.is_file():
        pytest.skip("import-linter is not installed (pip install -e .[test])")
    done = subprocess.run([str(script), "--no-cache"], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert "BROKEN" not in done.stdout and "KEPT" in done.stdout


def test_the_layers_contract_names_every_sub_package():
    """Every sub-package and module of pus6 sits in a layer (so a new one cannot slip past the contract)."""
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    layers = next(c for c in config["contracts"] if c["type"] == "layers")
    named = {part.strip() for layer in layers["layers"] for part in layer.replace(":", "|").split("|")}
    present = {p.stem if p.is_file() else p.name for p in (ROOT / "pus6").iterdir()
               if (p.suffix == ".py" and p.stem != "__init__") or (p / "__init__.py").is_file()}
    assert present == named


def test_pus6_top_level_holds_at_most_eight_modules():
    modules = sorted(p.name for p in (ROOT / "pus6").glob("*.py"))
    assert len(modules) <= 8, modules


def test_no_function_is_longer_than_eighty_lines():
    long = []
    for path in _python_files():
        for function in _functions(ast.parse(path.read_text())):
            where = f"{path.relative_to(ROOT).as_posix()}::{function.name}"
            if _body_lines(function) > MAX_FUNCTION_LINES and where not in LONG_LOOPS:
                long.append(f"{where} ({_body_lines(function)} lines)")
    assert not long, long


def _imports_inside_functions(path: Path):
    tree = ast.parse(path.read_text())
    for function in _functions(tree):
        for node in ast.walk(function):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                yield node


def test_imports_inside_functions_are_only_for_optional_heavy_dependencies():
    """pus6 imports its own modules at the top; inside a function only an optional or heavy third-party
    package, with a comment on the line or the line above saying which (e.g. ``# fmpy: optional``)."""
    bad = []
    for path in _python_files():
        lines = path.read_text().splitlines()
        for node in _imports_inside_functions(path):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
            top = {name.split(".")[0] for name in names}
            internal = isinstance(node, ast.ImportFrom) and node.level > 0 or top & {"pus6", "viewer", "fmu_src"}
            comment = "#" in lines[node.lineno - 1] or "#" in lines[node.lineno - 2]
            inside_pus6 = path.relative_to(ROOT).parts[0] == "pus6"
            if (internal and inside_pus6) or not comment or not (top <= LAZY_DEPENDENCIES or internal):
                bad.append(f"{path.relative_to(ROOT).as_posix()}:{node.lineno}: {ast.unparse(node)}")
    assert not bad, "\n".join(bad)
