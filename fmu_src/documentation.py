"""What every pus6 FMU carries in ``documentation/``: ``index.html`` and a reference result.

Both FMU kinds (``build_fmu.py``, ``fmu_src/native/build.py``) add, from the FMU's own
``modelDescription.xml``:

- ``documentation/index.html``: the model's equations in brief, how to reproduce the reference
  result, and every variable with its causality, type, unit, ``min``/``max``, start value and
  description;
- ``documentation/<Identifier>_ref.csv``: 2 s of paper case 1 at the 1-ms step as pus6's
  in-process simulation records it (``Scenario.run``), the outputs a host reads at each
  communication point, as the Reference-FMUs ship one per model;
- ``documentation/<Identifier>_in.csv`` (plant and controller): the inputs of that run in
  fmusim's ``--input-file`` format, and in index.html the ``--start-value`` settings of paper
  case 1 that differ from the FMU's start values.

An FMI 3.0 build (``documentation_files(..., fmi=3)``) has them in FMI 3.0's terms: one CSV column per
array, its elements separated by spaces, and an array's start value given whole.

The reference is pus6's, not a host's: ``tests/test_fmu_reference.py`` runs fmusim on each FMU
with these files and compares.
"""

from __future__ import annotations

import functools
import html
import shlex
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, fromstring

import numpy as np

from pus6.fmi.parameters import fmu_parameters
from pus6.scenario import load_scenario

__all__ = ["CASE", "DURATION", "SIGNALS", "add_documentation", "csv_text", "documentation_files", "reference_run"]

#: The run the reference results are of: scenario and duration (s), at the 1-ms step.
CASE, DURATION, STEP = "paper-case1", 2.0, 1e-3
#: Model identifier -> (role, input arrays, output arrays in the reference). The output a host reads
#: at t_k: the state after the step to t_k (plant, scenario), the forces of the step at t_(k-1)
#: (controller: it samples at t_k and publishes tau for [t_k, t_(k+1)) after its step).
SIGNALS = {
    "Pus6Plant": ("plant", ("tau", "wrench"), ("x", "x_dot", "d")),
    "Pus6Controller": ("controller", ("x", "x_dot", "x_d", "x_d_dot", "x_d_ddot"), ("tau", "dq_hat", "s")),
    "Pus6Scenario": ("scenario", (), ("x_d", "x_d_dot", "x_d_ddot", "wrench")),
}
#: The model's equations in brief (HTML), by role.
EQUATIONS = {
    "plant": (
        "<p>The platform pose <i>x</i> = [<i>p<sub>x</sub></i>, <i>p<sub>y</sub></i>, <i>p<sub>z</sub></i>, "
        "&alpha;, &beta;, &gamma;] (m, rad) obeys the virtual-work dynamics "
        "<i>M</i>(<i>x</i>) <i>&#7821;</i> + <i>b</i>(<i>x</i>, <i>&#7819;</i>) = <i>J</i>(<i>x</i>)<sup>T</sup> "
        "<i>&tau;</i> + <i>w</i>, with the relative modelling errors eps_M, eps_C, eps_G on the mass matrix, "
        "the velocity-product and the gravity terms (Eq. 29). <i>&tau;</i> (N) and the wrench <i>w</i> "
        "(N, N.m) are held over each communication step, integrated by RK4 in substeps of at most max_step. "
        "Outputs: <i>d</i> = the inverse kinematics of <i>x</i> (slider positions), "
        "<i>&#7693;</i> = <i>J</i> <i>&#7819;</i>, dq the true lumped uncertainty (Eq. 31).</p>"),
    "controller": (
        "<p>A sampled controller: at each doStep(<i>t</i>, <i>h</i>), <i>h</i> = period, it samples the "
        "measured state <i>x</i>, <i>&#7819;</i> (or, feedback 1, the encoder readings d_meas) and the "
        "reference <i>x<sub>d</sub></i>, <i>&#7819;<sub>d</sub></i>, <i>&#7821;<sub>d</sub></i>, computes "
        "the forces <i>&tau;</i> = <i>J</i><sup>-T</sup>(<i>M</i><sub>0</sub>(<i>&#7821;<sub>d</sub></i> + "
        "<i>v</i>) + <i>b</i><sub>0</sub>) of the law controller_kind on the nominal model, and holds "
        "them on [<i>t</i>, <i>t</i> + <i>h</i>). With supervisor 1 the safety supervisor may replace the "
        "reference by a jerk-limited stop (docs/safety.md).</p>"),
    "scenario": (
        "<p>The reference motion <i>x<sub>d</sub></i>(<i>t</i>) and its derivatives, and the disturbance "
        "wrench, at each communication point: paper case 1 or 2 (case 1, 2), or with case 0 "
        "offset + rate <i>t</i> + amplitude sin(omega <i>t</i> + phase) per axis and "
        "wrench_amplitude sin(wrench_omega <i>t</i>) + step_value on step_start &lt; <i>t</i> &lt; step_end.</p>"),
}
_COLUMNS = ("name", "causality", "variability", "type", "unit", "min", "max", "start", "description")


@functools.lru_cache(maxsize=1)
def reference_run() -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, dict[str, float | int]]]:
    """Time (s), recorded signals and FMU parameters by role of :data:`CASE` over :data:`DURATION`."""
    scenario = load_scenario(CASE)
    result = scenario.run(duration=DURATION)
    return result.time, {name: np.asarray(value) for name, value in result.signals.items()}, \
        fmu_parameters(scenario, STEP)


def csv_text(time: np.ndarray, columns: dict[str, np.ndarray], fmi: int = 2) -> str:
    """fmusim's CSV: a header ``time,name[1],...``, then one row per time, doubles written exactly; for an FMI 3.0
    FMU (``fmi`` 3) one column ``name`` per array, its elements separated by spaces (fmusim's FMI 3.0 format)."""
    if fmi == 3:
        cells = [[" ".join(repr(float(v)) for v in row) for row in values] for values in columns.values()]
        rows = [",".join([repr(float(t)), *(column[k] for column in cells)]) for k, t in enumerate(time)]
        return "\n".join([",".join(["time", *columns]), *rows]) + "\n"
    names, blocks = ["time"], [time[:, None]]
    for name, values in columns.items():
        names += [f"{name}[{i + 1}]" for i in range(values.shape[1])]
        blocks.append(values)
    table = np.hstack(blocks)
    return "\n".join([",".join(names), *(",".join(repr(float(v)) for v in row) for row in table)]) + "\n"


def _start_values(description: Element, role: str, fmi: int = 2) -> dict[str, str]:
    """The parameters of :data:`CASE` whose value differs from the FMU's start value, as fmusim's ``--start-value``
    text; for an FMI 3.0 FMU (``fmi`` 3) an array with such an element by its whole value (``x_dot0`` "0.0 0.05 ...")."""
    starts = {v.get("name"): v[0].get("start") for v in description.iter("ScalarVariable")}
    wanted = reference_run()[2][role]
    changed = [name for name, value in wanted.items()
               if name in starts and starts[name] is not None and float(starts[name]) != float(value)]
    if fmi == 2:
        return {name: repr(wanted[name]) for name in changed}
    arrays = {name.split("[", 1)[0] for name in changed}
    values: dict[str, list[str]] = {}
    for name, start in starts.items():
        base = name.split("[", 1)[0]
        if base in arrays:
            values.setdefault(base, []).append(repr(wanted[name]) if name in wanted else start)
    return {base: " ".join(parts) for base, parts in values.items()}


def _reference_section(identifier: str, role: str, starts: dict[str, str], has_inputs: bool) -> list[str]:
    """The equations in brief and how fmusim reproduces the reference result (HTML lines)."""
    command = ["fmusim --interface-type cs --stop-time 2 --output-interval 0.001"]
    command += [f"--start-value {name} {shlex.quote(value)}" for name, value in starts.items()]
    if has_inputs:
        command.append(f"--input-file documentation/{identifier}_in.csv")
    command.append(f"--output-file out.csv {identifier}.fmu")
    return [
        "<h2>Equations in brief</h2>", EQUATIONS[role],
        "<h2>Reference result</h2>",
        (f"<p><code>{identifier}_ref.csv</code>: {DURATION:g} s of {CASE} at a {STEP * 1e3:g}-ms step as pus6's "
         "in-process simulation records it. Reproduce it, in the folder the FMU is unpacked in, with:</p>"),
        f"<pre>{html.escape(' '.join(command))}</pre>",
    ]


def _index_html(description: Element, reference: list[str]) -> str:
    """``index.html``: the model's metadata, ``reference`` (HTML lines) and the variable table."""
    identifier = description.get("modelName")
    rows = []
    for variable in description.iter("ScalarVariable"):
        typed = variable[0]
        cells = [variable.get("name"), variable.get("causality", "local"), variable.get("variability", "continuous"),
                 typed.tag, typed.get("unit", ""), typed.get("min", ""), typed.get("max", ""), typed.get("start", ""),
                 variable.get("description", "")]
        rows.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>")
    meta = " &middot; ".join(html.escape(f"{k} {description.get(k)}") for k in ("version", "author", "license")
                             if description.get(k))
    return "\n".join([
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(identifier)}</title>",
        ("<style>body{font-family:sans-serif;max-width:70em;margin:auto}table{border-collapse:collapse}"
        "td,th{border:1px solid #bbb;padding:2px 6px;font-size:90%}</style></head><body>"),
        f"<h1>{html.escape(identifier)}</h1>", f"<p>{html.escape(description.get('description', ''))}</p>",
        (f"<p>pus6 {meta}. {html.escape(description.get('copyright', ''))}. Units and limits of every variable "
        "are below; docs/fmu.md and docs/fmu-variables.md of pus6 say more.</p>"),
        *reference,
        "<h2>Variables</h2>", "<table><tr>" + "".join(f"<th>{c}</th>" for c in _COLUMNS) + "</tr>", *rows,
        "</table></body></html>", "",
    ])


def documentation_files(description: Element, fmi: int = 2) -> dict[str, str]:
    """The ``documentation/`` files (archive name -> text) of the FMU described by ``description`` (per scalar, as
    FMI 2.0 declares it): for a model other than those of :data:`SIGNALS` (a test model), index.html only; for an
    FMI 3.0 build (``fmi`` 3) the CSV files and fmusim's start values by whole arrays (:func:`csv_text`)."""
    identifier = description.get("modelName")
    if identifier not in SIGNALS:
        return {"documentation/index.html": _index_html(description, [])}
    role, inputs, outputs = SIGNALS[identifier]
    time, signals, _ = reference_run()
    reference = {name: signals[name] for name in outputs}
    if role == "controller":  # read at t_k: the forces published by the step at t_(k-1); 0 before the first
        reference = {name: np.vstack([np.zeros((1, 6)), values[:-1]]) for name, values in reference.items()}
    starts = _start_values(description, role, fmi)
    files = {"documentation/index.html": _index_html(description, _reference_section(identifier, role, starts,
                                                                                      bool(inputs))),
             f"documentation/{identifier}_ref.csv": csv_text(time, reference, fmi)}
    if inputs:
        files[f"documentation/{identifier}_in.csv"] = csv_text(time, {name: signals[name] for name in inputs}, fmi)
    return files


def add_documentation(fmu: Path) -> Path:
    """Append :func:`documentation_files` to the FMU archive ``fmu`` (from its ``modelDescription.xml``)."""
    with zipfile.ZipFile(fmu) as archive:
        description = fromstring(archive.read("modelDescription.xml"))
        present = set(archive.namelist())
    files = documentation_files(description)
    if present & set(files):
        raise ValueError(f"{fmu} already has {sorted(present & set(files))}")
    with zipfile.ZipFile(fmu, "a", zipfile.ZIP_DEFLATED) as archive:
        for name, text in files.items():
            archive.writestr(name, text)
    return fmu
