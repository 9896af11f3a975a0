"""Run the native pus6 FMUs in a closed loop with plain fmpy (no pus6 master), print the largest error.

Builds them (``build_fmu.py --kind native``) unless the folder holds them; runs paper case 1, at each
communication step scenario and plant outputs -> controller -> plant (Gauss-Seidel, as ``pus6 run --fmu``).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from fmpy import extract, instantiate_fmu, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.simulation import apply_start_values

ROOT = Path(__file__).resolve().parents[1]


def open_fmu(path: Path, parameters: dict[str, float], tmp: str) -> tuple[FMU2Slave, Callable[..., list[int]]]:
    """An initialised instance of the FMU ``path`` (unzipped into ``tmp``), and the value references of 6-vectors."""
    md = read_model_description(str(path))
    fmu = instantiate_fmu(extract(str(path), f"{tmp}/{path.stem}"), md, "CoSimulation")
    if unknown := apply_start_values(fmu, md, parameters):
        raise ValueError(f"{path.name} has no parameter(s) {', '.join(unknown)}")
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    table = {v.name: v.valueReference for v in md.modelVariables}
    return fmu, lambda *signals: [table[f"{name}[{i}]"] for name in signals for i in range(1, 7)]


def main(fmu_dir: Path, duration: float, step: float = 1e-3) -> None:
    """Build the FMUs into ``fmu_dir`` if missing and run ``duration`` (s) at the communication step ``step`` (s)."""
    if not all((fmu_dir / f"Pus6{name}.fmu").is_file() for name in ("Plant", "Controller", "Scenario")):
        subprocess.run([sys.executable, ROOT / "build_fmu.py", "--kind", "native", "--out", fmu_dir], check=True)
    parameters = {"Pus6Plant": {"eps_M": 0.05, "eps_C": 0.05, "eps_G": 0.05, "x_dot0[2]": 0.05, "x_dot0[5]": 0.15},
                  "Pus6Controller": {"period": step}, "Pus6Scenario": {"case": 1}}  # paper case 1; others: defaults
    with tempfile.TemporaryDirectory() as tmp:
        (plant, p), (ctrl, c), (scen, s) = (open_fmu(fmu_dir / f"{m}.fmu", v, tmp) for m, v in parameters.items())
        worst, n = 0.0, round(duration / step)
        for k in range(n + 1):  # state and reference at t_k = k h -> controller -> plant inputs; then on to t_k+1
            x, ref = plant.getReal(p("x", "x_dot")), scen.getReal(s("x_d", "x_d_dot", "x_d_ddot", "wrench"))
            ctrl.setReal(c("x", "x_dot", "x_d", "x_d_dot", "x_d_ddot"), x + ref[:18])
            ctrl.doStep(k * step, step)
            plant.setReal(p("tau", "wrench"), ctrl.getReal(c("tau")) + ref[18:])
            worst = max(worst, *(abs(a - b) for a, b in zip(x[:3], ref[:3])))
            for fmu in (plant, scen) if k < n else ():
                fmu.doStep(k * step, step)
    print(f"fmpy loop: {duration:g} s of paper case 1 at h = {step:g} s, max position error {worst!r} m")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", type=Path, default=ROOT / "build" / "fmu-native", help="folder of the FMUs")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated time (s), default 2")
    main(**vars(parser.parse_args()))
