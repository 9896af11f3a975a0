"""Writing the C code of the native FMUs' generated functions (``python -m pus6.codegen``).

Usage::

    python -m pus6.codegen --out DIR [--fmus plant,controller,scenario,loop]

For each FMU (and ``loop``, the C kernels of the compiled in-process loop) it writes
``DIR/<fmu>_generated.c`` and ``DIR/<fmu>_generated.h`` (C99, no dependencies but libm). The
kernels must run as plain Python for the symbolic evaluation, so the command re-runs itself
with ``NUMBA_DISABLE_JIT=1`` when that is not set.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

__all__ = ["main", "generate", "generate_all", "FUNCTIONS"]


def _plant():
    from .plant import plant_functions

    return plant_functions()


def _controller():
    from .controller import controller_functions
    from .plant import pose_check_functions

    return [*controller_functions(), *pose_check_functions()]


def _scenario():
    from .scenario import scenario_functions

    return scenario_functions()


def _loop():
    from .loop import loop_functions

    return loop_functions()


#: FMUs whose C model checks poses: they get ``mechanism_constants.h`` (pus6's limits).
WITH_CONSTANTS = {"plant", "controller"}

#: FMU name -> the functions its C model calls; ``loop``: the compiled loop's (:mod:`pus6.codegen.loop`).
FUNCTIONS: dict[str, Callable[[], list]] = {
    "plant": _plant, "controller": _controller, "scenario": _scenario, "loop": _loop,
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
    if os.environ.get("NUMBA_DISABLE_JIT") != "1":
        env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
        command = [sys.executable, "-m", "pus6.codegen", "--out", str(out), "--fmus", ",".join(names)]
        result = subprocess.run(command, env=env, capture_output=True, text=True)
        if result.returncode != 0:
            raise RuntimeError(f"code generation failed:\n{result.stderr.strip()}")
        return [out / f"{n}_generated.{ext}" for n in names for ext in ("c", "h")] + (
            [out / "mechanism_constants.h"] if set(names) & WITH_CONSTANTS else []
        )
    import casadi

    paths = []
    for name in names:
        generator = casadi.CodeGenerator(
            f"{name}_generated.c", {"with_header": True, "casadi_real": "double", "casadi_int": "long long int"}
        )
        for function in FUNCTIONS[name]():
            generator.add(function)
        generator.generate(str(out) + os.sep)
        paths += [out / f"{name}_generated.c", out / f"{name}_generated.h"]
        if name in WITH_CONSTANTS:
            from .plant import constants_header

            (out / "mechanism_constants.h").write_text(constants_header())
            paths.append(out / "mechanism_constants.h")
    return paths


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
    args = parser.parse_args(argv)
    names = [n.strip() for n in args.fmus.split(",") if n.strip()]
    try:
        for path in generate_all(args.out, names):
            print(path)
    except (ValueError, RuntimeError) as exc:
        print(f"pus6.codegen: {exc}", file=sys.stderr)
        return 2
    return 0
