"""Build and run benchmarks/c_loop_master.c: pus6's closed loop over the native FMUs in a C master.

:func:`run_c_loop` writes the setup file the C master reads (the FMUs' libraries and GUIDs, the
parameters of :func:`pus6.fmi.parameters.fmu_parameters`, the value references of the signal groups),
runs it and returns the recorded signals with the same names as a
:class:`pus6.sim.simulation.SimulationResult`, and the wall time of the loop alone. The FMUs may be
FMI 2.0 or FMI 3.0 builds (``build_fmu.py --kind native --fmi 3``), with the C master built for
that version (:func:`build_c_loop_master` with ``fmi=3``): an FMI 3.0 array is one value reference,
and an array parameter is set whole (its elements not given keep their start values).
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pus6.fmi import FMU_FILES, fmu_parameters
from pus6.fmi.master import RECORD_COLUMNS
from pus6.scenario import Scenario
from pus6.tables import indexed_names

SOURCE = Path(__file__).resolve().parent / "c_loop_master.c"

#: Signal groups of the C master: (role, variable prefixes), in the order of its record columns.
GROUPS = {
    "plant_state": ("plant", ("d", "x", "x_dot")),
    "reference": ("scenario", ("x_d", "x_d_dot", "x_d_ddot", "wrench")),
    "ctrl_inputs": ("controller", ("x", "x_dot", "x_d", "x_d_dot", "x_d_ddot")),
    "ctrl_outputs": ("controller", ("tau", "dq_hat", "s")),
    "plant_inputs": ("plant", ("wrench", "tau")),
    "plant_dq": ("plant", ("dq",)),
}


@dataclass
class CLoopRun:
    """What the C master recorded: ``time`` (s), ``signals`` by name (N, 6), wall times of the loop and of
    the setup, CPU time of the loop (s)."""

    time: np.ndarray
    signals: dict[str, np.ndarray]
    loop_seconds: float
    setup_seconds: float
    cpu_seconds: float
    failure: str


def build_c_loop_master(out_dir: Path, optimisation: tuple[str, ...] = ("-O2",), fmi: int = 2) -> Path:
    """Compile the C master (gcc with ``optimisation``, fmpy's FMI headers) for FMI version ``fmi`` (2 or 3)
    into ``out_dir``."""
    import fmpy  # fmpy: its FMI headers

    if fmi not in (2, 3):
        raise ValueError(f"fmi = {fmi!r}: the C master is built for FMI 2 or 3")
    exe = Path(out_dir) / ("c_loop_master" if fmi == 2 else "c_loop_master_fmi3")
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-std=c99", *optimisation, *(["-DPUS6_FMI3"] if fmi == 3 else []), "-Wall", "-Wextra",
                    "-Werror", "-I", str(headers), "-o", str(exe), str(SOURCE), "-ldl", "-lm"], check=True)
    return exe


def run_c_loop(exe: Path, fmu_dir: Path, scenario: Scenario, duration: float, step: float = 1e-3,
               parameters: dict[str, dict[str, float | int]] | None = None, divergence_limit: float = 0.1) -> CLoopRun:
    """Run ``scenario`` for ``duration`` s at ``step`` s through the native FMUs in ``fmu_dir``.

    ``parameters`` adds FMU parameters by role, as :func:`pus6.fmi.master.cosimulate`'s.
    """
    from fmpy import read_model_description

    steps = round(duration / step)
    values = fmu_parameters(scenario, step)
    for role, extra in (parameters or {}).items():
        values[role] = {**values[role], **extra}
    work = Path(tempfile.mkdtemp(prefix="pus6_c_loop_"))
    try:
        lines, variables, fmi3 = [], {}, False
        for role in ("scenario", "controller", "plant"):
            fmu = Path(fmu_dir) / FMU_FILES[role]
            description = read_model_description(str(fmu))
            identifier = description.coSimulation.modelIdentifier
            fmi3 = description.fmiVersion.startswith("3")
            binary = f"binaries/{'x86_64-linux' if fmi3 else 'linux64'}/{identifier}.so"
            with zipfile.ZipFile(fmu) as archive:
                archive.extract(binary, work / role)
            variables[role] = {v.name: v for v in description.modelVariables}
            lines.append(f"fmu {role} {work / role / binary} {description.guid}")
            lines += (_fmi3_parameter_lines if fmi3 else _parameter_lines)(role, variables[role], values[role])
        for group, (role, prefixes) in GROUPS.items():
            names = prefixes if fmi3 else [n for prefix in prefixes for n in indexed_names(prefix)]
            refs = [variables[role][n].valueReference for n in names]
            lines.append(f"refs {group} {len(refs)} {' '.join(map(str, refs))}")
        (work / "setup.txt").write_text("\n".join(lines) + "\n")
        done = subprocess.run([str(exe), str(work / "setup.txt"), str(steps), repr(step), repr(divergence_limit),
                               str(work / "record.csv")], check=False, capture_output=True, text=True)
        if done.returncode not in (0, 1):
            raise RuntimeError(f"c_loop_master failed (exit {done.returncode}): {done.stderr[-2000:]}")
        report = dict(line.split(" ", 1) for line in done.stdout.splitlines())
        timing = report["rows"].split()
        record = np.loadtxt(work / "record.csv", delimiter=",", skiprows=1, ndmin=2)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    signals = {name: record[:, 1 + column : 7 + column] for name, column in RECORD_COLUMNS.items()}
    return CLoopRun(time=record[:, 0], signals=signals, loop_seconds=float(timing[2]), setup_seconds=float(timing[4]),
                    cpu_seconds=float(timing[6]), failure=report.get("failure", ""))


def _parameter_lines(role: str, variables: dict, values: dict[str, float | int]) -> list[str]:
    """Setup lines of the FMI 2.0 parameters ``values`` of ``role`` (one per scalar)."""
    return [f"{'integer' if variables[name].type == 'Integer' else 'real'} {role} {variables[name].valueReference} "
            f"{float(value)!r}" for name, value in values.items()]


def _fmi3_parameter_lines(role: str, variables: dict, values: dict[str, float | int]) -> list[str]:
    """Setup lines of the parameters ``values`` of ``role``, named per element as in FMI 2.0
    (``rail_points[1,2]``), for FMI 3.0: a scalar per line, an array whole (the elements not in
    ``values`` from its start values, in storage order)."""
    arrays: dict[str, dict[str, float | int]] = {}
    lines = []
    for name, value in values.items():
        base = name.split("[", 1)[0]
        if variables[base].dimensions:
            arrays.setdefault(base, {})[name] = value
        else:
            kind = "integer" if variables[base].type.startswith("Int") else "real"
            lines.append(f"{kind} {role} {variables[base].valueReference} {float(value)!r}")
    for base, given in arrays.items():
        variable = variables[base]
        shape = tuple(int(d.start) for d in variable.dimensions)
        start = [float(v) for v in str(variable.start).split()]
        elements = [f"{base}[{','.join(str(i + 1) for i in index)}]" for index in np.ndindex(shape)]
        unknown = set(given) - set(elements)
        if unknown or variable.type != "Float64" or len(start) != len(elements):
            raise ValueError(f"{role}: cannot set the FMI 3.0 array {base} {shape} ({variable.type}, "
                             f"{len(start)} start values) from {', '.join(sorted(unknown)) or 'its elements'}")
        array = [float(given.get(name, default)) for name, default in zip(elements, start)]
        lines.append(f"array {role} {variable.valueReference} {len(array)} {' '.join(map(repr, array))}")
    return lines
