"""Build a native (compiled, Python-free) FMI 2.0 or FMI 3.0 FMU of pus6.

An FMU is compiled from the shared layer ``fmi2_layer.c``/``fmi2_layer.h`` (this folder), a
``config.h`` generated here from the FMU's model description, one hand-written model
``model_<name>.c``/``model_<name>.h`` and the model's generated C files (CasADi). The model
description is derived from the Python (pythonfmu) slave class of the same FMU, so both kinds
have the same variables, value references, causalities, variabilities, units, start values
and descriptions and slot into the same SSP. See ``README.md`` in this folder for the
contract between the layer and a model.

The archive holds ``modelDescription.xml``, ``binaries/linux64/<id>.so`` (its dynamic
dependencies are checked to be only libc and libm), ``binaries/win64/<id>.dll`` when the
MinGW-w64 cross compiler is installed, ``sources/`` with every C file, the headers and a
``CMakeLists.txt``, and ``documentation/`` (``fmu_src/documentation.py``: index.html and the
reference result).

With ``fmi=3`` the FMU is an FMI 3.0 one from the same model and generated C files: the layer is
``fmi3_layer.c`` (sharing ``layer_common.h`` with the FMI 2.0 layer), the model description is
:func:`fmu_src.native.fmi3_description.fmi3_description` of the FMI 2.0 one (arrays with dimensions,
Float64/Int32) and ``sources/buildDescription.xml`` lists the build.
"""

from __future__ import annotations

import copy
import hashlib
import importlib.util
import re
import shutil
import sys
import tempfile
import time
import uuid
import zipfile
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, SubElement, tostring

from fmu_src.documentation import add_documentation, documentation_files
from fmu_src.native import fmi3_description as fmi3
from fmu_src.native.objects import CompileError, compile_objects, run_tool
from pus6 import __version__ as pus6_version
from pus6 import codegen
from pus6.model.dynamics import MAX_SUBSTEPS

__all__ = [
    "CMAKE_MINIMUM",
    "FMI_VERSIONS",
    "LINUX64_OPTIMISATION",
    "MAX_SUBSTEPS",
    "STATE_FORMAT_VERSION",
    "WIN64_COMPILER",
    "NativeBuildError",
    "build_native",
    "build_native_all",
    "build_native_fmu",
    "cmake_lists",
    "compile_linux64",
    "config_header",
    "model_sources",
    "native_description",
    "python_description",
    "slave_class",
]

HERE = Path(__file__).resolve().parent
FMU_SRC = HERE.parent
#: The shared hand-written layer of each FMI version (fmi2_layer.h is the model's contract in both).
LAYER_FILES = {
    2: ("fmi2_layer.c", "fmi2_layer.h", "layer_common.h", "casadi_call.h", "mechanism_checks.h"),
    3: ("fmi3_layer.c", "fmi3_layer.h", "fmi2_layer.h", "layer_common.h", "casadi_call.h", "mechanism_checks.h"),
}
#: The FMI headers (2-clause BSD, Modelica Association), as shipped inside fmpy: an FMI 3.0 build takes
#: FMI 2.0's type headers too, for the types of the model hooks.
FMI_HEADERS = {
    2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
    3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h", "fmi2FunctionTypes.h",
        "fmi2TypesPlatform.h"),
}
#: The FMI versions a native FMU is built for.
FMI_VERSIONS = (2, 3)
#: The folders under binaries/ of the linux64 and win64 binaries, per FMI version (FMI 3.0: platform tuples).
PLATFORMS = {2: ("linux64", "win64"), 3: ("x86_64-linux", "x86_64-windows")}
#: Cross compiler for binaries/win64 (Debian package gcc-mingw-w64-x86-64).
WIN64_COMPILER = "x86_64-w64-mingw32-gcc"
#: Optimisation flags of the linux64 binary: portable (no -march). With -std=c99 gcc fuses no multiply-add
#: (-ffp-contract=off is its default in ISO C), so every operation rounds as in pus6's kernels; faster flags
#: are measured by benchmarks/bench_native_fmu.py (docs/fmu.md).
LINUX64_OPTIMISATION = ("-O1",)
#: Shared libraries a linux64 binary may need.
ALLOWED_LINUX_NEEDED = {"libc.so.6", "libm.so.6"}
#: DLLs a win64 binary may import (the C runtime and the kernel, present on every Windows).
ALLOWED_WIN64_DLLS = {"kernel32.dll", "msvcrt.dll"}
#: Capability flags of every native FMU (FMI 2.0 CoSimulation attributes).
NATIVE_CAPABILITIES = {
    "needsExecutionTool": "false",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "providesDirectionalDerivative": "false",
    "canNotUseMemoryManagementFunctions": "true",
}
#: Model Exchange of a native FMU (modelIdentifier -> what it offers besides co-simulation): the continuous
#: states in the order of ``fmi2GetContinuousStates`` (``x`` then ``x_dot``: der(x) = x_dot), the local variable
#: the native FMU adds for the derivative of the second (``x_ddot``: its unit, description), and the number
#: of event indicators of the model's ``model_event_indicators`` (``config.h`` ``PUS6_N_EVENT_INDICATORS``).
MODEL_EXCHANGE = {
    "Pus6Plant": {
        "states": ("x", "x_dot"),
        "acceleration": "x_ddot",
        "units": ("m/s2",) * 3 + ("rad/s2",) * 3,
        "description": "pose acceleration, the derivative of x_dot (Model Exchange)",
        "knowns": ("x", "x_dot", "tau", "wrench"),
        "event_indicators": 26,
    },
}
#: Format of the FMU states the layer writes (fmi2GetFMUstate, fmi2SerializeFMUstate): the version in
#: every state's header (``PUS6_STATE_VERSION`` of ``config.h``); a state of another version is refused.
#: Version 1 was the untagged layout before the header (issue 20).
STATE_FORMAT_VERSION = 2
#: The least CMake that ``sources/CMakeLists.txt`` accepts: 3.15 sets policy CMP0091 (MSVC runtime
#: library selection) to NEW, without which its static MSVC runtime request is ignored.
CMAKE_MINIMUM = "3.15"
_GUID_NAMESPACE = uuid.UUID("6f1c1e52-31a4-4d1e-9a53-7075733666d0")

_CAUSALITY = {"parameter": "CAUSALITY_PARAMETER", "calculatedParameter": "CAUSALITY_CALCULATED_PARAMETER",
              "input": "CAUSALITY_INPUT", "output": "CAUSALITY_OUTPUT", "local": "CAUSALITY_LOCAL",
              "independent": "CAUSALITY_INDEPENDENT"}
_VARIABILITY = {"constant": "VARIABILITY_CONSTANT", "fixed": "VARIABILITY_FIXED", "tunable": "VARIABILITY_TUNABLE",
                "discrete": "VARIABILITY_DISCRETE", "continuous": "VARIABILITY_CONTINUOUS"}
_TYPES = {"Real": "VAR_REAL", "Integer": "VAR_INTEGER"}


class NativeBuildError(RuntimeError):
    """A native FMU could not be built; the message says which step and why."""


# ------------------------------------------------------------------------- model description
def slave_class(script: Path) -> type:
    """The ``Pus6Slave`` subclass defined in a slave script (imported with ``fmu_src`` on the path).

    Parameters
    ----------
    script : Path
        A slave script such as ``fmu_src/plant.py``; it may import ``common`` (``fmu_src/common.py``).
    """
    added = str(FMU_SRC) not in sys.path
    if added:
        sys.path.insert(0, str(FMU_SRC))
    try:
        spec = importlib.util.spec_from_file_location(f"_pus6_native_{script.stem}", script)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        common = sys.modules["common"]
    finally:
        if added:
            sys.path.remove(str(FMU_SRC))
    classes = [c for c in vars(module).values()
               if isinstance(c, type) and c.__module__ == module.__name__ and issubclass(c, common.Pus6Slave)]
    if len(classes) != 1:
        raise NativeBuildError(f"{script} must define exactly one Pus6Slave subclass, found {len(classes)}")
    return classes[0]


def python_description(cls: type, native: bool = False) -> Element:
    """The ``modelDescription.xml`` root the Python (pythonfmu) FMU of ``cls`` carries; with ``native``, without
    the variables only the Python kind carries (``Pus6Slave.native_xml``: the child in the loop)."""
    slave = cls(instance_name="description", resources=None)
    return slave.native_xml() if native else slave.to_xml()


def native_description(python_xml: Element, source_files: list[str], guid: str) -> Element:
    """Derive the native FMU's model description from the Python FMU's.

    Variables, units, structure and experiment stay as they are; the GUID, the generation
    tool, the capability flags (:data:`NATIVE_CAPABILITIES`) and ``<SourceFiles>`` change.

    Parameters
    ----------
    python_xml : Element
        Root from :func:`python_description`.
    source_files : list of str
        The C files to compile, relative to ``sources/``.
    guid : str
        The native build's GUID (also compiled into the binary).
    """
    import casadi  # casadi: its version goes into the description; 0.2 s to import, only here

    root = copy.deepcopy(python_xml)
    root.set("guid", guid)
    root.set("generationTool", f"pus6 {pus6_version} native FMU builder (CasADi {casadi.__version__} C code)")
    cosim = root.find("CoSimulation")
    for name, value in NATIVE_CAPABILITIES.items():
        cosim.set(name, value)
    for old in cosim.findall("SourceFiles"):
        cosim.remove(old)
    files = SubElement(cosim, "SourceFiles")
    for name in source_files:
        SubElement(files, "File", {"name": name})
    spec = MODEL_EXCHANGE.get(cosim.get("modelIdentifier"))
    if spec is not None:
        _add_model_exchange(root, spec, source_files)
    return root


def _add_model_exchange(root: Element, spec: dict, source_files: list[str]) -> None:
    """The ``<ModelExchange>`` interface of :data:`MODEL_EXCHANGE`'s ``spec`` in ``root``, in place: the element
    (before ``<CoSimulation>``, as the schema orders them), the acceleration variables, the ``derivative``
    attributes, ``numberOfEventIndicators`` and ``<ModelStructure><Derivatives>`` (FMI 2.0 section 3.3)."""
    cosim = root.find("CoSimulation")
    attributes = {"modelIdentifier": cosim.get("modelIdentifier"), **NATIVE_CAPABILITIES,
                  "providesDirectionalDerivative": "true"}
    exchange = Element("ModelExchange", attributes)
    files = SubElement(exchange, "SourceFiles")
    for name in source_files:
        SubElement(files, "File", {"name": name})
    root.insert(list(root).index(cosim), exchange)
    root.set("numberOfEventIndicators", str(spec["event_indicators"]))
    variables = root.find("ModelVariables")
    index = {v.get("name"): k + 1 for k, v in enumerate(variables)}  # 1-based, as ModelStructure counts
    position, rate = spec["states"]
    for k, unit in enumerate(spec["units"], start=1):
        index[f"{spec['acceleration']}[{k}]"] = len(variables) + 1
        variable = SubElement(variables, "ScalarVariable", {
            "name": f"{spec['acceleration']}[{k}]", "valueReference": str(len(variables)),
            "description": spec["description"], "causality": "local", "variability": "continuous"})
        SubElement(variable, "Real", {"unit": unit, "derivative": str(index[f"{rate}[{k}]"])})
        list(variables)[index[f"{rate}[{k}]"] - 1].find("Real").set("derivative", str(index[f"{position}[{k}]"]))
    knowns = " ".join(str(index[f"{name}[{k}]"]) for name in spec["knowns"] for k in range(1, 7))
    structure = root.find("ModelStructure")
    derivatives = Element("Derivatives")
    for k in range(1, 7):
        SubElement(derivatives, "Unknown", {"index": str(index[f"{rate}[{k}]"]),
                                            "dependencies": str(index[f"{rate}[{k}]"])})
    for k in range(1, 7):
        SubElement(derivatives, "Unknown", {"index": str(index[f"{spec['acceleration']}[{k}]"]),
                                            "dependencies": knowns})
    structure.insert(1 if structure.find("Outputs") is not None else 0, derivatives)
    initial = structure.find("InitialUnknowns")
    for k in range(1, 7):
        SubElement(initial, "Unknown", {"index": str(index[f"{spec['acceleration']}[{k}]"]), "dependencies": ""})


def _c_identifier(name: str) -> str:
    return re.sub(r"\W", "_", name)


def config_header(description: Element, model_header: str, extra: Sequence[str] = ()) -> str:
    """Text of ``config.h`` for a (per-scalar, FMI 2.0) model description (see ``fmi2_layer.h`` for what it
    defines), with the lines ``extra`` (an FMI 3.0 build: :func:`fmu_src.native.fmi3_description.config_lines`).

    Raises
    ------
    NativeBuildError
        If value references are not 0 .. N-1 in order, an array's elements are not
        contiguous, or a variable has a type the layer does not handle.
    """
    identifier = description.find("CoSimulation").get("modelIdentifier")
    variables = list(description.find("ModelVariables"))
    exchange = MODEL_EXCHANGE.get(identifier) if description.find("ModelExchange") is not None else None
    rows, bases = [], {}
    for index, variable in enumerate(variables):
        name, vr = variable.get("name"), int(variable.get("valueReference"))
        if vr != index:
            raise NativeBuildError(f"variable {name} has value reference {vr}, expected {index} (0 .. N-1 in order)")
        typed = variable[0]
        if typed.tag not in _TYPES:
            raise NativeBuildError(f"variable {name} is {typed.tag}; the native layer handles Real and Integer only")
        start = typed.get("start")
        start_value = repr(float(int(start) if typed.tag == "Integer" else float(start))) if start else "0.0"
        rows.append(f'    {{"{name}", {_TYPES[typed.tag]}, {_CAUSALITY[variable.get("causality", "local")]}, '
                    f'{_VARIABILITY[variable.get("variability", "continuous")]}, {1 if start else 0}, {start_value}}}')
        base = _c_identifier(name.split("[", 1)[0])
        first, count = bases.get(base, (vr, 0))
        if first + count != vr:
            raise NativeBuildError(f"elements of {base} are not contiguous (value reference {vr} for {name})")
        bases[base] = (first, count + 1)
    lines = [
        f"/* config.h of {identifier}: generated by fmu_src/native/build.py from modelDescription.xml. */",
        "#ifndef PUS6_FMU_CONFIG_H", "#define PUS6_FMU_CONFIG_H", "",
        f'#define MODEL_IDENTIFIER_STRING "{identifier}"',
        f'#define MODEL_GUID "{description.get("guid")}"',
        f'#define MODEL_HEADER "{model_header}"',
        f"#define N_VARIABLES {len(variables)}",
        f"#define PUS6_STATE_VERSION {STATE_FORMAT_VERSION}  /* fmu_src/native/build.py STATE_FORMAT_VERSION */",
        f"#define PUS6_MAX_SUBSTEPS {MAX_SUBSTEPS}L  /* pus6.model.dynamics.MAX_SUBSTEPS */", "", *extra,
    ]
    if exchange is not None:
        lines += ["/* Model Exchange (fmu_src/native/build.py MODEL_EXCHANGE). */", "#define PUS6_MODEL_EXCHANGE 1",
                  f"#define PUS6_N_STATES {6 * len(exchange['states'])}",
                  f"#define PUS6_N_EVENT_INDICATORS {exchange['event_indicators']}", ""]
    lines += [
        "/* Value reference of each scalar / of the first element of each array (row-major), and sizes. */",
    ]
    for base, (first, count) in bases.items():
        lines += [f"#define VR_{base} {first}", f"#define N_{base} {count}"]
    lines += ["", "/* name, type, causality, variability, has start, start: one row per value reference. */",
              "#define MODEL_VARIABLE_TABLE { \\", ", \\\n".join(rows) + " \\", "}", "", "#endif", ""]
    return "\n".join(lines)


def cmake_lists(identifier: str, c_files: list[str]) -> str:
    """A ``CMakeLists.txt`` that builds ``<identifier>`` (.so/.dll/.dylib) from ``sources/``."""
    return f"""# Builds the {identifier} FMU binary from these sources (see docs/fmu.md, "Native FMUs: building
# from sources"):   cmake -S sources -B build && cmake --build build --config Release
# The library lands in build/ (or build/Release with Visual Studio); copy it into the FMU's
# binaries/<platform>/ folder (linux64, win64, darwin64) as {identifier}.so / .dll / .dylib.
# CMake {CMAKE_MINIMUM} or later: policy CMP0091 NEW, so that MSVC_RUNTIME_LIBRARY below takes effect.
cmake_minimum_required(VERSION {CMAKE_MINIMUM})
cmake_policy(SET CMP0091 NEW)
project({identifier} C)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_library({identifier} SHARED {' '.join(c_files)})
set_target_properties({identifier} PROPERTIES PREFIX "" C_VISIBILITY_PRESET hidden)
target_include_directories({identifier} PRIVATE ${{CMAKE_CURRENT_SOURCE_DIR}})
if(MSVC)
  set_property(TARGET {identifier} PROPERTY MSVC_RUNTIME_LIBRARY "MultiThreaded")
  target_compile_definitions({identifier} PRIVATE _CRT_SECURE_NO_WARNINGS)
else()
  target_link_libraries({identifier} PRIVATE m)
endif()
"""


# ----------------------------------------------------------------------------------- compiling
def _run(command: list[str], what: str) -> str:
    """:func:`fmu_src.native.objects.run_tool`, its failure as a :class:`NativeBuildError` saying ``what`` failed."""
    try:
        return run_tool(command)
    except CompileError as exc:
        raise NativeBuildError(f"{what}: {exc}") from None


def compile_linux64(sources: Path, c_files: list[str], target: Path,
                    optimisation: Sequence[str] = LINUX64_OPTIMISATION, fmi: int = 2) -> Path:
    """gcc -fPIC -shared with ``optimisation`` (default :data:`LINUX64_OPTIMISATION`) and only the functions
    of FMI version ``fmi`` exported (``fmi2*`` or ``fmi3*``); checks NEEDED and the exports. Each C file is
    compiled on its own, or its object taken from the cache (:mod:`fmu_src.native.objects`)."""
    flags = ["-std=c99", *optimisation, "-fPIC", "-fvisibility=hidden", "-Wall"]
    with tempfile.TemporaryDirectory(prefix="pus6native_objects_") as work:
        objects = _objects("gcc", flags, sources, c_files, Path(work), target)
        _run(["gcc", "-shared", "-o", str(target), *map(str, objects), "-lm"], f"linking {target.name}")
    dynamic = _run(["readelf", "-d", str(target)], "readelf")
    needed = set(re.findall(r"\(NEEDED\).*\[(.+?)\]", dynamic))
    if not needed <= ALLOWED_LINUX_NEEDED:
        raise NativeBuildError(f"{target.name} needs {sorted(needed - ALLOWED_LINUX_NEEDED)}; only "
                               f"{sorted(ALLOWED_LINUX_NEEDED)} are allowed")
    symbols = _run(["nm", "-D", "--defined-only", str(target)], "nm").split()
    foreign = [s for s in symbols[2::3] if not s.startswith(f"fmi{fmi}")]  # lines: address, type, name
    if foreign:
        raise NativeBuildError(f"{target.name} exports symbols other than fmi{fmi}*: {foreign[:10]}")
    return target


def compile_win64(sources: Path, c_files: list[str], target: Path) -> Path:
    """Cross-compile the win64 DLL with MinGW-w64 (static libgcc); checks the imported DLLs."""
    with tempfile.TemporaryDirectory(prefix="pus6native_objects_") as work:
        objects = _objects(WIN64_COMPILER, ["-std=c99", "-O1", "-Wall"], sources, c_files, Path(work), target)
        _run([WIN64_COMPILER, "-shared", "-static-libgcc", "-o", str(target), *map(str, objects)],
             f"linking {target.name}")
    dump = _run(["x86_64-w64-mingw32-objdump", "-p", str(target)], "objdump")
    imported = {name.lower() for name in re.findall(r"DLL Name: (\S+)", dump)}
    if not imported <= ALLOWED_WIN64_DLLS:
        raise NativeBuildError(f"{target.name} imports {sorted(imported - ALLOWED_WIN64_DLLS)}; only "
                               f"{sorted(ALLOWED_WIN64_DLLS)} are allowed")
    return target


def _objects(compiler: str, flags: list[str], sources: Path, c_files: list[str], work: Path, target: Path) -> list[Path]:
    """:func:`fmu_src.native.objects.compile_objects`, its failure as a :class:`NativeBuildError` naming ``target``."""
    try:
        return compile_objects(compiler, flags, sources, c_files, work)
    except CompileError as exc:
        raise NativeBuildError(f"compiling {target.name}: {exc}") from None


def _support_headers(models: list[Path], known: set[str]) -> list[Path]:
    """Hand-written headers the model files include (``#include "x.h"``) from their own folder or
    this one, that are not among the ``known`` file names (e.g. ``casadi_call.h``)."""
    found: list[Path] = []
    for model in filter(Path.is_file, models):
        for name in re.findall(r'^\s*#\s*include\s+"([^"]+)"', model.read_text(), flags=re.MULTILINE):
            if name in known or name == "config.h" or any(p.name == name for p in found):
                continue
            for folder in (model.parent, HERE):
                if (folder / name).is_file():
                    found.append(folder / name)
                    break
    return found


def _fmi_headers(fmi: int) -> list[Path]:
    import fmpy  # fmpy: optional (pus6[fmu]), the FMI headers it ships

    folder = Path(fmpy.__file__).parent / "c-code"
    return [folder / name for name in FMI_HEADERS[fmi]]


# -------------------------------------------------------------------------------- packaging
def _source_files(model_c: Path, model_h: Path, generated: list[Path], fmi: int) -> list[Path]:
    """Every file of ``sources/`` but ``config.h`` and ``CMakeLists.txt``, checked: present, names unique."""
    files = [HERE / name for name in LAYER_FILES[fmi]] + _fmi_headers(fmi) + [Path(model_c), Path(model_h)]
    files += [Path(p) for p in generated]
    files += _support_headers([Path(model_c), Path(model_h)], {p.name for p in files})
    names = [p.name for p in files]
    reserved = {"config.h", "CMakeLists.txt", "buildDescription.xml"}
    duplicates = sorted({n for n in names if names.count(n) > 1} | (reserved & set(names)))
    if duplicates:
        raise NativeBuildError(f"source file name(s) used twice in sources/: {duplicates}")
    missing = [str(p) for p in files if not p.is_file()]
    if missing:
        raise NativeBuildError(f"missing source file(s): {missing}")
    return files


def _descriptions(cls: type, files: list[Path], c_files: list[str], fmi: int) -> tuple[Element, Element, list[str]]:
    """The FMU's model description, the per-scalar one ``config.h`` is generated from, and the extra lines
    of ``config.h``: for FMI 2.0 the one :func:`native_description`; for FMI 3.0 its conversion
    (:func:`fmu_src.native.fmi3_description.fmi3_description`, the controller with its ``period`` as
    ``fixedInternalStepSize``)."""
    python_xml = python_description(cls, native=True)
    digest = hashlib.sha256(tostring(python_xml.find("ModelVariables")))  # the FMI 3.0 layer's files differ
    for path in files:
        digest.update(path.name.encode() + path.read_bytes())
    guid = "{" + str(uuid.uuid5(_GUID_NAMESPACE, digest.hexdigest())) + "}"
    description = native_description(python_xml, c_files, guid)
    if fmi == 2:
        return description, description, []
    spec = MODEL_EXCHANGE.get(description.find("CoSimulation").get("modelIdentifier"))
    flat = fmi3.fmi3_scalars(description, spec["event_indicators"] if spec else 0)
    fixed_step = None
    if description.find("CoSimulation").get("canHandleVariableCommunicationStepSize") == "false":
        period = [v for v in description.iter("ScalarVariable") if v.get("name") == "period"]
        fixed_step = float(period[0][0].get("start")) if period else None
    return fmi3.fmi3_description(flat, fixed_step), flat, fmi3.config_lines(flat)


def build_native_fmu(cls: type, out_dir: Path, generated: list[Path], model_c: Path, model_h: Path,
                     win64: bool | None = None, validate: bool = True, fmi: int = 2) -> Path:
    """Build ``<out_dir>/<Identifier>.fmu`` for the slave class ``cls`` from the given C files.

    Parameters
    ----------
    cls : type
        The Python slave class whose model description the FMU takes over.
    out_dir : Path
        Output folder (created if needed).
    generated : list of Path
        Generated C sources (``.c``, compiled) and headers (``.h``) of the model.
    model_c, model_h : Path
        The hand-written model (defines the hooks of ``fmi2_layer.h`` and ``ModelState``).
    win64 : bool, optional
        Build ``binaries/win64``: True requires the cross compiler, False skips it, None
        (default) builds it when :data:`WIN64_COMPILER` is installed.
    validate : bool
        Check the FMU with ``fmpy.validation.validate_fmu``.
    fmi : int
        FMI version, 2 (default) or 3 (:data:`FMI_VERSIONS`).

    Returns
    -------
    Path
        The ``.fmu`` file.
    """
    if fmi not in FMI_VERSIONS:
        raise NativeBuildError(f"FMI version {fmi!r} is not built; choose from {FMI_VERSIONS}")
    files = _source_files(model_c, model_h, generated, fmi)
    c_files = [p.name for p in files if p.suffix == ".c"]
    description, flat, extra = _descriptions(cls, files, c_files, fmi)
    identifier = flat.find("CoSimulation").get("modelIdentifier")
    if win64 is None:
        win64 = shutil.which(WIN64_COMPILER) is not None
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu = out_dir / f"{identifier}.fmu"
    with tempfile.TemporaryDirectory(prefix=f"pus6native_{identifier}_") as tmp:
        root = Path(tmp)
        sources = root / "sources"
        sources.mkdir()
        for path in files:
            shutil.copyfile(path, sources / path.name)
        (sources / "config.h").write_text(config_header(flat, Path(model_h).name, extra))
        (sources / "CMakeLists.txt").write_text(cmake_lists(identifier, c_files))
        if fmi == 3:
            (sources / "buildDescription.xml").write_bytes(fmi3.build_description(identifier, c_files))
        _compile_binaries(root, sources, c_files, identifier, win64, fmi)
        xml = parseString(tostring(description, "UTF-8")).toprettyxml(encoding="UTF-8")
        with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("modelDescription.xml", xml)
            for path in sorted(p for p in root.rglob("*") if p.is_file()):
                archive.write(path, path.relative_to(root).as_posix())
    if fmi == 2:
        add_documentation(fmu)
    else:  # from the per-scalar description: documentation.py reads FMI 2.0 ScalarVariables
        with zipfile.ZipFile(fmu, "a", zipfile.ZIP_DEFLATED) as archive:
            for name, text in documentation_files(flat, fmi=3).items():
                archive.writestr(name, text)
    if validate:
        from fmpy.validation import validate_fmu  # fmpy: optional (pus6[fmu])

        problems = validate_fmu(str(fmu))
        if problems:
            raise NativeBuildError(f"{fmu} failed validation:\n" + "\n".join(problems))
    return fmu


def _compile_binaries(root: Path, sources: Path, c_files: list[str], identifier: str, win64: bool, fmi: int) -> None:
    """``root/binaries/linux64/<identifier>.so`` and, with ``win64``, ``binaries/win64/<identifier>.dll`` (FMI
    3.0: ``x86_64-linux``, ``x86_64-windows``): the two compilers side by side."""
    jobs = [(partial(compile_linux64, fmi=fmi), PLATFORMS[fmi][0], ".so")]
    jobs += [(compile_win64, PLATFORMS[fmi][1], ".dll")] if win64 else []
    with ThreadPoolExecutor(len(jobs)) as pool:
        futures = []
        for compile_, platform, suffix in jobs:
            (root / "binaries" / platform).mkdir(parents=True)
            futures.append(pool.submit(compile_, sources, c_files, root / "binaries" / platform /
                                       f"{identifier}{suffix}"))
        for future in futures:
            future.result()


def build_native(name: str, out_dir: Path, generated: list[Path], model_c: Path, model_h: Path,
                 win64: bool | None = None, validate: bool = True, fmi: int = 2) -> Path:
    """Build the native FMU ``name`` (``plant``, ``controller`` or ``scenario``) into ``out_dir``.

    The model description comes from the Python slave in ``fmu_src/<name>.py``; the other
    arguments are those of :func:`build_native_fmu`.
    """
    script = FMU_SRC / f"{name}.py"
    if not script.is_file():
        raise NativeBuildError(f"no slave script {script} for FMU {name!r}")
    return build_native_fmu(slave_class(script), out_dir, generated, model_c, model_h, win64, validate, fmi)


def model_sources(name: str) -> tuple[Path, Path]:
    """The hand-written model of FMU ``name``: ``fmu_src/native/model_<name>.c`` and ``.h``."""
    return HERE / f"model_{name}.c", HERE / f"model_{name}.h"


def build_native_all(out_dir: Path, names: list[str], validate: bool = True, fmi: int = 2) -> list[Path]:
    """Generate the C code (``pus6.codegen.generate``) and build the native FMUs ``names`` (FMI version ``fmi``).

    ``pus6.codegen.generate(name, folder)`` writes the generated C files of FMU ``name``
    into ``folder`` and returns their paths; the model is :func:`model_sources`.
    """
    generate = getattr(codegen, "generate", None)
    if generate is None:
        raise NativeBuildError("pus6.codegen.generate(name, folder) is not available: the code generator is missing")
    built = []
    with tempfile.TemporaryDirectory(prefix="pus6native_generated_") as tmp:
        for name in names:
            start = time.perf_counter()
            model_c, model_h = model_sources(name)
            if not (model_c.is_file() and model_h.is_file()):
                raise NativeBuildError(f"no native model for {name!r}: {model_c} and {model_h} are needed")
            folder = Path(tmp) / name
            folder.mkdir()
            generated = [Path(p) for p in generate(name, folder)]
            fmu = build_native(name, out_dir, generated, model_c, model_h, validate=validate, fmi=fmi)
            with zipfile.ZipFile(fmu) as archive:
                platforms = sorted({n.split("/")[1] for n in archive.namelist() if n.startswith("binaries/")})
            print(f"built {fmu} ({', '.join(platforms)}) in {time.perf_counter() - start:.1f} s")
            built.append(fmu)
    return built
