"""Writing the C code of the native FMUs' generated functions (``python -m pus6.codegen``).

Usage::

    python -m pus6.codegen --out DIR [--fmus plant,controller,scenario,loop]

For each FMU (and ``loop``, the C kernels of the compiled in-process loop) it writes
``DIR/<fmu>_generated.c`` and ``DIR/<fmu>_generated.h`` (C99, no dependencies but libm), and the
headers of :data:`HEADERS` (pus6's constants, rules and controller kinds). The kernels must run as
plain Python for the symbolic evaluation, so the command re-runs itself with
``NUMBA_DISABLE_JIT=1`` when that is not set; ``--kinds module:name,...`` has that process register
the controller kinds added to :data:`pus6.control.registry.CONTROLLER_KINDS` in this one
(:meth:`~pus6.control.registry.ControllerKinds.register_from`).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import casadi

from ..control.registry import CONTROLLER_KINDS
from .controller import controller_functions
from .drives import drive_functions
from .headers import (
    child_rules_header,
    controller_config_header,
    controller_constants_header,
    drive_constants_header,
    mechanism_constants_header,
    mechanism_rules_header,
)
from .loop import loop_functions
from .plant import plant_functions, pose_check_functions
from .scenario import scenario_functions

__all__ = ["main", "generate", "generate_all", "FUNCTIONS"]


def _controller() -> list:
    return [*controller_functions(), *pose_check_functions()]


def _plant() -> list:
    return [*plant_functions(), *drive_functions()]


#: FMU name -> the headers written for its C model from pus6's Python definitions: file name ->
#: its text. The models that check poses get pus6's limits and the mechanism's rules; the
#: controller its kinds (:mod:`pus6.codegen.headers`).
HEADERS: dict[str, dict[str, Callable[[], str]]] = {
    "plant": {"mechanism_constants.h": mechanism_constants_header, "mechanism_rules.h": mechanism_rules_header,
              "drive_constants.h": drive_constants_header, "child_rules.h": child_rules_header},
    "controller": {"mechanism_constants.h": mechanism_constants_header, "mechanism_rules.h": mechanism_rules_header,
                   "controller_config.h": controller_config_header, "controller_constants.h": controller_constants_header},
}

#: FMU name -> the functions its C model calls; ``loop``: the compiled loop's (:mod:`pus6.codegen.loop`).
FUNCTIONS: dict[str, Callable[[], list]] = {
    "plant": _plant, "controller": _controller, "scenario": scenario_functions, "loop": loop_functions,
}


def generate(name: str, out: Path) -> list[Path]:
    """Write ``<name>_generated.c`` and ``.h`` for the FMU ``name`` into ``out``; returns the paths.

    Runs in this process if ``NUMBA_DISABLE_JIT=1`` is set, else in a child process.

    Raises
    ------
    ValueError
        For an unknown FMU name.
    RuntimeError
        If the generation fails (the message holds the child's error output).
    """
    return generate_all(out, [name])


def generate_all(out: Path, names: Sequence[str]) -> list[Path]:
    """:func:`generate` for several FMU names at once (one symbolic session)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    unknown = [n for n in names if n not in FUNCTIONS]
    if unknown:
        raise ValueError(f"unknown FMU name(s) {unknown}; choose from {list(FUNCTIONS)}")
    headers = {header: text for n in names for header, text in HEADERS.get(n, {}).items()}
    if os.environ.get("NUMBA_DISABLE_JIT") != "1":
        _generate_in_child(out, names)
        return [out / f"{n}_generated.{ext}" for n in names for ext in ("c", "h")] + [out / h for h in headers]
    paths = []
    for name in names:
        generator = casadi.CodeGenerator(
            f"{name}_generated.c", {"with_header": True, "casadi_real": "double", "casadi_int": "long long int"}
        )
        for function in FUNCTIONS[name]():
            generator.add(function)
        generator.generate(str(out) + os.sep)
        paths += [out / f"{name}_generated.c", out / f"{name}_generated.h"]
    for header, text in headers.items():
        (out / header).write_text(text())
        paths.append(out / header)
    return paths


def _generate_in_child(out: Path, names: Sequence[str]) -> None:
    """``python -m pus6.codegen`` for ``names`` in a child process with ``NUMBA_DISABLE_JIT=1``, which
    registers the controller kinds added in this process (their modules on its ``PYTHONPATH``)."""
    added = CONTROLLER_KINDS.extensions()
    sources = [f"{kind.sample.__module__}:{kind.name}" for kind in added]
    roots = dict.fromkeys(str(_import_root(kind.sample.__module__)) for kind in added)
    path = os.pathsep.join([*roots, *filter(None, [os.environ.get("PYTHONPATH")])])
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", **({"PYTHONPATH": path} if path else {})}
    command = [sys.executable, "-m", "pus6.codegen", "--out", str(out), "--fmus", ",".join(names)]
    command += ["--kinds", ",".join(sources)] if sources else []
    result = subprocess.run(command, env=env, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"code generation failed:\n{result.stderr.strip()}")


def _import_root(module: str) -> Path:
    """The folder from which ``module`` (imported in this process) is imported by its name."""
    file = Path(sys.modules[module].__file__).resolve()
    return file.parents[module.count(".") + (file.name == "__init__.py")]


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(
        prog="python -m pus6.codegen",
        description="Write the C code generated from pus6's kernels for the native FMUs (CasADi).",
    )
    parser.add_argument("--out", type=Path, required=True, help="folder for <fmu>_generated.c/.h")
    parser.add_argument(
        "--fmus", default=",".join(FUNCTIONS), help=f"comma-separated FMU names (default {','.join(FUNCTIONS)})"
    )
    parser.add_argument("--kinds", default="", help="controller kinds to register first: comma-separated module:name")
    args = parser.parse_args(argv)
    names = [n.strip() for n in args.fmus.split(",") if n.strip()]
    try:
        for source in filter(None, (s.strip() for s in args.kinds.split(","))):
            module, _, name = source.partition(":")
            CONTROLLER_KINDS.register_from(module, name)
        for path in generate_all(args.out, names):
            print(path)
    except (ValueError, RuntimeError) as exc:
        print(f"pus6.codegen: {exc}", file=sys.stderr)
        return 2
    return 0
