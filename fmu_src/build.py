"""Build the pus6 FMUs (FMI 2.0 co-simulation) and the SSP that connects them: the code behind
``pus6 fmu build`` (:mod:`fmu_src.cli`) and the repository's ``build_fmu.py``.

``--kind python`` (default) builds the pythonfmu FMUs described below; ``--kind native`` the
compiled, Python-free FMUs of ``fmu_src/native`` (same variables, see ``fmu_src/native/README.md``).
The sources are found beside this module: :data:`ROOT` holds ``pus6/`` and ``fmu_src/`` in the
repository and in an installed pus6 (site-packages) alike.

Each FMU bundles a copy of the ``pus6`` package it was built from, renamed ``pus6_<tag>``
where the tag is a hash of the sources, and its slave script and the shared adapter module
under names carrying the same tag. FMUs from different pus6 versions therefore never share
code inside one interpreter (pythonfmu runs every FMU in the host's interpreter, with one
``sys.modules``), and an FMU never picks up a ``pus6`` the host imported.

After building, every FMU is checked with ``fmpy.validation.validate_fmu`` and the build
fails if a problem is reported. The SSP ``pus6_loop.ssp`` (SSP 1.0: the three FMUs, their
connections and the paper case 1 parameters as the parameter set ``paper-case1``) is written
next to them when all three are built, and with the plant ``plant-holding-forces.csv``: the
plant's inputs that hold the platform at rest at home, for ``fmusim --input-file`` (docs/fmu.md).
"""

from __future__ import annotations

import argparse
import hashlib
import re
import shutil
import sys
import tempfile
import time
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, tostring

import numpy as np

# Imported up front: a pus6 FMU loaded later in this process imports the copy of pythonfmu
# it carries, which has no binaries to build with; the builder must be this installed one.
from pythonfmu.builder import FmuBuilder

from fmu_src.documentation import CASE, DURATION, add_documentation, csv_text, reference_run
from fmu_src.options import DEFAULT_OUT, FMUS
from pus6 import Mechanism

#: The folder holding ``pus6/`` and ``fmu_src/``: the repository, or site-packages of an installed pus6.
ROOT = Path(__file__).resolve().parents[1]

#: pythonfmu model options written into modelDescription.xml (canHandleVariableCommunicationStepSize
#: comes from each slave class's ``variable_step``).
OPTIONS = {"needsExecutionTool": True, "canGetAndSetFMUstate": False}


def source_tag(root: Path = ROOT) -> str:
    """Hash (10 hex digits) of every file that goes into an FMU: ``pus6/`` and ``fmu_src/`` under ``root``."""
    digest = hashlib.sha256()
    package, source = root / "pus6", root / "fmu_src"
    files = sorted(p for p in [*package.rglob("*.py"), *package.rglob("*.toml"), *source.glob("*.py")])
    for path in files:
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:10]


def versioned_source(text: str, tag: str) -> str:
    """Point the imports of a slave script at the versioned package and adapter module."""
    text = re.sub(r"^from pus6(\.|\s)", rf"from pus6_{tag}\1", text, flags=re.MULTILINE)
    text = re.sub(r"^import pus6\b", f"import pus6_{tag} as pus6", text, flags=re.MULTILINE)
    return re.sub(r"^from common import", f"from pus6fmu_common_{tag} import", text, flags=re.MULTILINE)


def stage(name: str, tag: str, folder: Path, root: Path = ROOT) -> tuple[Path, list[Path]]:
    """Write the versioned slave script and its project files (from ``root``) into ``folder``."""
    source = root / "fmu_src"
    package = folder / f"pus6_{tag}"
    shutil.copytree(root / "pus6", package, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc"))
    common = folder / f"pus6fmu_common_{tag}.py"
    common.write_text(versioned_source((source / "common.py").read_text(), tag))
    bootstrap = (source / "bootstrap.py").read_text().replace("__PUS6_PACKAGE__", f"pus6_{tag}")
    slave = (source / FMUS[name]).read_text()
    future = "from __future__ import annotations\n"
    head_end = slave.index(future) + len(future)  # docstring and __future__ import stay first
    script = folder / f"pus6fmu_{name}_{tag}.py"
    script.write_text(slave[:head_end] + "\n" + bootstrap + "\n" + versioned_source(slave[head_end:], tag))
    return script, [package, common]


def build(out: Path, names: list[str] | None = None, validate: bool = True, root: Path = ROOT) -> list[Path]:
    """Build the named FMUs (default all) from the sources under ``root`` into ``out``; returns their paths."""
    names = list(FMUS) if names is None else names
    tag = source_tag(root)
    out.mkdir(parents=True, exist_ok=True)
    built = []
    with tempfile.TemporaryDirectory(prefix="pus6fmu_") as tmp:
        for name in names:
            start = time.perf_counter()
            folder = Path(tmp) / name
            folder.mkdir()
            script, project_files = stage(name, tag, folder, root)
            fmu = FmuBuilder.build_FMU(script, dest=out, project_files=project_files, **OPTIONS)
            with zipfile.ZipFile(fmu) as archive:
                if not any(n.startswith("binaries/linux64/") for n in archive.namelist()):
                    raise SystemExit(
                        f"{fmu} has no binaries/linux64 library: the pythonfmu in use "
                        f"({sys.modules['pythonfmu'].__file__}) is an FMU's bundled copy; build in a fresh process"
                    )
            built.append(add_documentation(Path(fmu)))
            print(f"built {fmu} (pus6 tag {tag}) in {time.perf_counter() - start:.1f} s")
    if validate:
        from fmpy.validation import validate_fmu  # fmpy: optional (pus6[fmu])

        for fmu in built:
            problems = validate_fmu(str(fmu))
            if problems:
                raise SystemExit(f"{fmu} failed validation:\n" + "\n".join(problems))
            print(f"validated {fmu.name}: no problems")
    return built


#: Connections of the closed loop: (from component, output, to component, input), vectors of 6.
CONNECTIONS = (
    ("scenario", "x_d", "controller", "x_d"),
    ("scenario", "x_d_dot", "controller", "x_d_dot"),
    ("scenario", "x_d_ddot", "controller", "x_d_ddot"),
    ("scenario", "wrench", "plant", "wrench"),
    ("plant", "x", "controller", "x"),
    ("plant", "x_dot", "controller", "x_dot"),
    ("controller", "tau", "plant", "tau"),
)

#: SSP parameter values of the paper's case 1 at h = 1 ms (everything else keeps the FMU defaults).
SSP_PARAMETERS = {
    "plant": {"eps_M": 0.05, "eps_C": 0.05, "eps_G": 0.05, **{f"x_dot0[{i + 1}]": v for i, v in
                                                              enumerate((0.0, 0.05, 0.0, 0.0, 0.15, 0.0))}},
    "controller": {"controller_kind": 0, "period": 1e-3},
    "scenario": {"case": 1},
}
SSP_PARAMETER_SET = "paper-case1"
SSP_STEP = 1e-3
SSP_STOP = 50.0

_SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
_SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
_SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
#: The master step in the SSD, in the two annotations the SSP hosts read (SSP 1.0's schema has no
#: SimulationInformation of its own): annotation type -> (prefix, namespace, element path).
STEP_ANNOTATIONS = {
    "org.openmodelica": ("oms", "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
                         ("Annotations", "SimulationInformation")),
    "org.open-simulation-platform": ("osp", "http://opensimulationplatform.com/SSP/OSPAnnotations",
                                     ("SimulationInformation",)),
}
#: The loop's reference result in the SSP (and beside it): plant.x and plant.x_dot of 2 s of paper
#: case 1 in-process (pus6.fmi.check_loop_result compares a host's run with it).
LOOP_REFERENCE = "pus6_loop_ref.csv"


def _connectors(fmu: Path) -> list[tuple[str, str, str]]:
    """(name, kind, type) of the inputs, outputs and parameters of an FMU."""
    from fmpy import read_model_description  # fmpy: optional (pus6[fmu])

    out = []
    for v in read_model_description(str(fmu)).modelVariables:
        if v.causality in ("input", "output", "parameter"):
            out.append((v.name, v.causality, v.type))
    return out


def write_ssp(out: Path, fmus: dict[str, Path]) -> Path:
    """Write ``pus6_loop.ssp``: the three FMUs, their connections and the case-1 parameters."""
    root = Element("ssd:SystemStructureDescription", {
        "xmlns:ssc": _SSC, "xmlns:ssd": _SSD, "xmlns:ssv": _SSV, "name": "pus6_loop", "version": "1.0",
    })
    system = SubElement(root, "ssd:System", {"name": "pus6_loop"})
    elements = SubElement(system, "ssd:Elements")
    parameter_files = {}
    for role, fmu in fmus.items():
        component = SubElement(elements, "ssd:Component", {
            "name": role, "source": f"resources/{fmu.name}", "type": "application/x-fmu-sharedlibrary",
        })
        connectors = SubElement(component, "ssd:Connectors")
        for name, kind, type_ in _connectors(fmu):
            connector = SubElement(connectors, "ssd:Connector", {"name": name, "kind": kind})
            SubElement(connector, f"ssc:{type_}")
        if SSP_PARAMETERS.get(role):
            bindings = SubElement(component, "ssd:ParameterBindings")
            SubElement(bindings, "ssd:ParameterBinding", {"source": f"resources/{role}.ssv"})
            parameter_files[f"resources/{role}.ssv"] = _ssv(SSP_PARAMETERS[role], fmu)
    connections = SubElement(system, "ssd:Connections")
    for start, output, end, input_ in CONNECTIONS:
        for i in range(1, 7):
            SubElement(connections, "ssd:Connection", {
                "startElement": start, "startConnector": f"{output}[{i}]",
                "endElement": end, "endConnector": f"{input_}[{i}]",
            })
    _step_annotations(system)
    SubElement(root, "ssd:DefaultExperiment", {"startTime": "0", "stopTime": f"{SSP_STOP:g}"})
    ssp = out / "pus6_loop.ssp"
    time_, signals, _ = reference_run()
    reference = csv_text(time_, {"plant.x": signals["x"], "plant.x_dot": signals["x_dot"]})
    (out / LOOP_REFERENCE).write_text(reference)
    with zipfile.ZipFile(ssp, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("SystemStructure.ssd", '<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, "unicode"))
        for role, fmu in fmus.items():
            archive.write(fmu, f"resources/{fmu.name}")
        for name, text in parameter_files.items():
            archive.writestr(name, text)
        archive.writestr(f"resources/{LOOP_REFERENCE}", reference)
    print(f"wrote {ssp} (parameter set {SSP_PARAMETER_SET!r}, communication step {SSP_STEP} s, reference result "
          f"{LOOP_REFERENCE}: {DURATION:g} s of {CASE})")
    return ssp


def _step_annotations(system: Element) -> None:
    """The master step :data:`SSP_STEP` as ``FixedStepMaster`` in each of :data:`STEP_ANNOTATIONS`."""
    annotations = SubElement(system, "ssd:Annotations")
    for kind, (prefix, namespace, path) in STEP_ANNOTATIONS.items():
        node = SubElement(annotations, "ssc:Annotation", {"type": kind})
        for index, name in enumerate(path):
            node = SubElement(node, f"{prefix}:{name}", {f"xmlns:{prefix}": namespace} if index == 0 else {})
        SubElement(node, f"{prefix}:FixedStepMaster", {"description": "pus6 fixed step (the controller's period)",
                                                       "stepSize": f"{SSP_STEP:g}"})


def _ssv(values: dict[str, float | int], fmu: Path) -> str:
    types = {name: type_ for name, _, type_ in _connectors(fmu)}
    root = Element("ssv:ParameterSet", {"xmlns:ssc": _SSC, "xmlns:ssv": _SSV, "version": "1.0",
                                        "name": SSP_PARAMETER_SET})
    parameters = SubElement(root, "ssv:Parameters")
    for name, value in values.items():
        parameter = SubElement(parameters, "ssv:Parameter", {"name": name})
        SubElement(parameter, f"ssv:{types[name]}", {"value": repr(value)})
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, "unicode")


def write_variable_docs(path: Path, fmus: dict[str, Path]) -> Path:
    """Write a markdown table of every variable of every FMU (name, causality, type, unit, min, max,
    start, text) and of the units they declare, from the FMUs' ``modelDescription.xml``."""
    from fmpy import read_model_description  # fmpy: optional (pus6[fmu])

    lines = [
        "# FMU variables",
        "",
        ("Generated by `python build_fmu.py --docs docs/fmu-variables.md` from the built FMUs' "
         "`modelDescription.xml`; do not edit by hand. Array elements are 1-based (`x[1]` ... `x[6]`, "
         "`rail_points[1,1]` ... `rail_points[6,3]`). Every Real has its unit per element (a pose: m, m, m, "
         "rad, rad, rad); unit `1` is dimensionless, and a Real with no unit has none fixed (its description "
         "says why). `min`/`max` are inclusive bounds (an exclusive one, such as a gain > 0, is given as "
         "its nearest inclusive bound; the FMU's checks are stricter). These are the pythonfmu FMUs; the native "
         "FMUs have the same variables with the same value references up to the String parameters `child_scenario` "
         "and `scenario_text`, not those or any variable after them (the child in the loop and any scenario's "
         "reference, docs/fmu.md), and the native plant adds `x_ddot[1]` ... `x_ddot[6]` (Model Exchange) in their "
         "place."),
    ]
    units: dict[str, str] = {}
    for role, fmu in fmus.items():
        md = read_model_description(str(fmu))
        units.update({u.name: ", ".join(f"{k} {getattr(u.baseUnit, k)}" for k in _BASE_UNITS
                                        if u.baseUnit is not None and getattr(u.baseUnit, k))
                      for u in md.unitDefinitions})
        lines += ["", f"## {md.coSimulation.modelIdentifier} (`{fmu.name}`, role `{role}`)", "",
                  md.description or "", "", "| variable | causality | type | unit | min | max | start | description |",
                  "|---|---|---|---|---|---|---|---|"]
        for v in md.modelVariables:
            cells = [v.unit, v.min, v.max, v.start]
            lines.append(f"| `{v.name}` | {v.causality} | {v.type} | "
                         + " | ".join("" if c is None else str(c) for c in cells) + f" | {v.description or ''} |")
    lines += ["", "## Units", "", "The `UnitDefinitions` of the FMUs: each unit in SI base units (exponents).", "",
              "| unit | base units |", "|---|---|", *(f"| `{name}` | {base or '(dimensionless)'} |"
                                                  for name, base in sorted(units.items()))]
    path.write_text("\n".join(lines) + "\n")
    print(f"wrote {path}")
    return path


#: The base-unit exponents of FMI 2.0's ``BaseUnit`` (fmpy's attribute names).
_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


#: The fmusim input file written beside a built plant FMU (:func:`write_plant_inputs`).
PLANT_INPUTS = "plant-holding-forces.csv"


def write_plant_inputs(out: Path, plant_fmu: Path, stop: float = SSP_STOP) -> Path:
    """Write ``out/plant-holding-forces.csv``: the plant's inputs that hold its platform at rest at home.

    One column ``time`` (s), then one per input variable of ``plant_fmu``, named as in its
    modelDescription.xml (``tau[1]`` .. ``tau[6]``: actuator forces, N; ``wrench[1]`` ..
    ``wrench[6]``: external wrench, N and N m, zero; the other inputs keep their start values), in fmusim's
    ``--input-file`` format; two
    rows, at 0 and ``stop`` (s), with the same values. The forces are pus6's inverse dynamics of
    the paper's mechanism (the plant's default parameters) at its home pose, at rest. For an FMI 3.0 plant
    the columns are the arrays ``tau`` and ``wrench``, their six values separated by spaces (fmusim's format).
    """
    from fmpy import read_model_description  # fmpy: optional (pus6[fmu])

    mechanism = Mechanism.paper()
    tau = mechanism.inverse_dynamics(np.asarray(mechanism.params.home_pose, dtype=float), np.zeros(6), np.zeros(6))
    description = read_model_description(str(plant_fmu))
    names = [v.name for v in description.modelVariables if v.causality == "input"
             and v.name.split("[", 1)[0] in ("tau", "wrench")]  # the others (the child's) keep their start values
    if description.fmiVersion.startswith("3"):  # one column per array, its elements separated by spaces
        values = {"tau": " ".join(repr(float(force)) for force in tau), "wrench": " ".join(["0.0"] * 6)}
    else:
        values = {f"tau[{i + 1}]": repr(float(force)) for i, force in enumerate(tau)}
    unknown = set(values) - set(names)
    if unknown:
        raise SystemExit(f"{plant_fmu} has no input(s) {', '.join(sorted(unknown))}; its inputs: {', '.join(names)}")
    rows = [",".join([repr(time_), *(values.get(name, "0.0") for name in names)]) for time_ in (0.0, stop)]
    path = out / PLANT_INPUTS
    path.write_text("\n".join([",".join(["time", *names]), *rows]) + "\n")
    print(f"wrote {path} (fmusim --input-file: the holding forces of the home pose)")
    return path


def run_build(args: argparse.Namespace, base: Path) -> int:
    """Build the FMUs that ``args`` (:func:`fmu_src.options.add_build_arguments`) name, their SSP when
    all three are built and the plant's input file; the default output folder is :data:`DEFAULT_OUT`
    of the kind under ``base``. Returns the exit status, 0 (a failed build raises SystemExit)."""
    fmi = getattr(args, "fmi", 2)
    if fmi == 3 and args.kind != "native":
        raise SystemExit("--fmi 3: FMI 3.0 FMUs are built of the native kind only (--kind native --fmi 3); "
                         "the pythonfmu FMUs are FMI 2.0")
    out = args.out if args.out is not None else base / DEFAULT_OUT[args.kind]
    names = args.fmus
    if args.kind == "native":
        from fmu_src.native.build import NativeBuildError, build_native_all  # casadi: heavy, native kind only

        try:  # fmi only when 3: FMI 2.0 is build_native_all's default
            built = build_native_all(out, names, validate=not args.no_validate, **({"fmi": 3} if fmi == 3 else {}))
        except NativeBuildError as exc:
            raise SystemExit(f"native FMU build failed: {exc}") from None
    else:
        built = build(out, names, validate=not args.no_validate)
    if set(FMUS) <= set(names) and fmi == 3:
        print("no SSP for FMI 3.0 FMUs: pus6_loop.ssp connects the FMI 2.0 ones (build with --fmi 2)")
    elif set(FMUS) <= set(names):
        write_ssp(out, dict(zip(names, built)))
    if "plant" in names:
        write_plant_inputs(out, built[names.index("plant")])
    if args.docs is not None:
        write_variable_docs(args.docs, dict(zip(names, built)))
    return 0
