"""The FMI 3.0 model description of a native pus6 FMU, from its FMI 2.0 one (:mod:`fmu_src.native.build`).

An FMI 3.0 build (``build_native_fmu(..., fmi=3)``) starts from the same per-scalar description as
the FMI 2.0 build (:func:`fmu_src.native.build.native_description`), plus the
independent variable ``time`` and, with Model Exchange, the local array ``event_indicators`` that
``<ModelStructure><EventIndicator>`` needs (:func:`fmi3_scalars`). ``config.h`` is generated from that per-scalar description, so the
model code sees the same ``VR_*``/``N_*``; :func:`fmi3_description` groups its scalars into FMI 3.0
variables: ``x[1]`` .. ``x[6]`` become one ``Float64`` ``x`` with ``<Dimension start="6"/>`` and the
value reference of ``x[1]``, Reals become Float64 and Integers Int32. A unit is given where every
element has the same one; an array whose elements differ (a pose: m, m, m, rad, rad, rad) has none, and
its description lists the unit of each element. ``MODEL_FMI3_SIZES`` (:func:`config_lines`) tells the
layer how many elements each variable has.
"""

from __future__ import annotations

import copy
from xml.etree.ElementTree import Element, SubElement, tostring

__all__ = [
    "EVENT_INDICATORS",
    "build_description",
    "config_lines",
    "fmi3_description",
    "fmi3_scalars",
    "variable_groups",
]

#: The local Float64 array of the event indicators (Model Exchange) in an FMI 3.0 build.
EVENT_INDICATORS = "event_indicators"

_TYPES = {"Real": "Float64", "Integer": "Int32"}
#: FMI 3.0 attributes of ``<CoSimulation>`` and ``<ModelExchange>`` shared by every native FMU.
_COMMON = {"needsExecutionTool": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
           "canGetAndSetFMUState": "true", "canSerializeFMUState": "true", "providesAdjointDerivatives": "false",
           "providesPerElementDependencies": "false"}
_CO_SIMULATION = {"providesDirectionalDerivatives": "false", "maxOutputDerivativeOrder": "0",
                  "providesIntermediateUpdate": "false", "mightReturnEarlyFromDoStep": "false",
                  "canReturnEarlyAfterIntermediateUpdate": "false", "hasEventMode": "false",
                  "providesEvaluateDiscreteStates": "false"}
_MODEL_EXCHANGE = {"providesDirectionalDerivatives": "true", "needsCompletedIntegratorStep": "true",
                   "providesEvaluateDiscreteStates": "false"}
#: Root attributes taken over from the FMI 2.0 description (``guid`` becomes ``instantiationToken``).
_ROOT = ("modelName", "description", "author", "version", "copyright", "license", "generationTool",
         "generationDateAndTime", "variableNamingConvention")


def fmi3_scalars(description: Element, event_indicators: int = 0) -> Element:
    """A copy of the per-scalar ``description`` with what FMI 3.0 adds appended (value references after the
    last): ``event_indicators`` local Reals ``event_indicators[k]`` (Model Exchange; FMI 3.0 counts them in
    ``<ModelStructure>``, not in ``numberOfEventIndicators``) and the independent variable ``time`` (s),
    which FMI 3.0 wants declared."""
    flat = copy.deepcopy(description)
    flat.attrib.pop("numberOfEventIndicators", None)
    variables = flat.find("ModelVariables")
    for k in range(1, event_indicators + 1):
        variable = SubElement(variables, "ScalarVariable", {
            "name": f"{EVENT_INDICATORS}[{k}]", "valueReference": str(len(variables)),
            "description": "event indicators of Model Exchange: positive while the state is valid (stroke, "
                           "workspace and conditioning limits; fmi3GetEventIndicators)",
            "causality": "local", "variability": "continuous"})
        SubElement(variable, "Real")
    time = SubElement(variables, "ScalarVariable", {"name": "time", "valueReference": str(len(variables)),
                                                    "description": "simulation time", "causality": "independent",
                                                    "variability": "continuous"})
    SubElement(time, "Real", {"unit": "s"})
    return flat


def variable_groups(description: Element) -> list[list[Element]]:
    """The scalars of ``description`` grouped into FMI 3.0 variables: consecutive elements of one array."""
    groups: list[list[Element]] = []
    for variable in description.find("ModelVariables"):
        base = variable.get("name").split("[", 1)[0]
        if groups and "[" in variable.get("name") and groups[-1][0].get("name").split("[", 1)[0] == base:
            groups[-1].append(variable)
        else:
            groups.append([variable])
    return groups


def _shape(group: list[Element]) -> tuple[int, ...]:
    """The dimensions of an array from its elements' 1-based indices (``rail_points[6,3]``: (6, 3))."""
    if "[" not in group[0].get("name"):
        return ()
    indices = [tuple(int(i) for i in v.get("name").split("[", 1)[1].rstrip("]").split(",")) for v in group]
    return tuple(max(column) for column in zip(*indices))


def _variable(group: list[Element], vr_of_index: dict[str, str]) -> Element:
    """One FMI 3.0 variable for the scalars of ``group``."""
    first, typed = group[0], group[0][0]
    tag = _TYPES[typed.tag]
    attributes = {"name": first.get("name").split("[", 1)[0], "valueReference": first.get("valueReference")}
    for name in ("description", "causality", "variability", "initial"):
        if first.get(name) is not None:
            attributes[name] = first.get(name)
    units = [v[0].get("unit") for v in group]
    for name in ("unit", "min", "max", "nominal"):
        values = {v[0].get(name) for v in group}
        if len(values) == 1 and None not in values:
            attributes[name] = values.pop()
    if len(set(units)) > 1:
        attributes["description"] = (attributes.get("description", "") + "; unit of each element: "
                                     + ", ".join(u or "none" for u in units)).lstrip("; ")
    if all(v[0].get("start") is not None for v in group):
        attributes["start"] = " ".join(v[0].get("start") for v in group)
    if typed.get("derivative") is not None:
        attributes["derivative"] = vr_of_index[typed.get("derivative")]
    element = Element(tag, attributes)
    for size in _shape(group):
        SubElement(element, "Dimension", {"start": str(size)})
    return element


def _structure(description: Element, vr_of_index: dict[str, str], event_indicators: str | None) -> Element:
    """``<ModelStructure>`` of FMI 3.0 from FMI 2.0's: each list per variable (first appearance), the
    dependencies as the value references of the variables they name."""
    old = description.find("ModelStructure")
    structure = Element("ModelStructure")
    for list_name, tag in (("Outputs", "Output"), ("Derivatives", "ContinuousStateDerivative"),
                           ("InitialUnknowns", "InitialUnknown")):
        entries: dict[str, set[str] | None] = {}
        for unknown in old.findall(f"{list_name}/Unknown"):
            vr = vr_of_index[unknown.get("index")]
            deps = unknown.get("dependencies")
            named = None if deps is None else {vr_of_index[i] for i in deps.split()}
            if vr in entries and (entries[vr] is None or named is None):
                entries[vr] = None
            else:
                entries[vr] = (entries.get(vr) or set()) | (named or set())
        for vr, deps in entries.items():
            attributes = {"valueReference": vr}
            if deps is not None:
                attributes["dependencies"] = " ".join(sorted(deps, key=int))
            SubElement(structure, tag, attributes)
    if event_indicators is not None:
        SubElement(structure, "EventIndicator", {"valueReference": event_indicators})
    return structure


def fmi3_description(description: Element, fixed_step: float | None = None) -> Element:
    """The FMI 3.0 ``modelDescription.xml`` root for the per-scalar FMI 2.0 ``description``.

    Parameters
    ----------
    description : Element
        The native FMI 2.0 description (with what :func:`fmi3_scalars` adds).
    fixed_step : float, optional
        ``fixedInternalStepSize`` of ``<CoSimulation>`` (s): the one step the FMU takes (the controller's
        ``period``), with ``canHandleVariableCommunicationStepSize="false"``.
    """
    root = Element("fmiModelDescription", {"fmiVersion": "3.0"})
    for name in _ROOT:
        if description.get(name) is not None:
            root.set(name, description.get(name))
    root.set("instantiationToken", description.get("guid"))
    root.set("description", root.get("description", "").replace("FMI 2.0 CS", "FMI 3.0"))
    identifier = description.find("CoSimulation").get("modelIdentifier")
    if description.find("ModelExchange") is not None:
        SubElement(root, "ModelExchange", {"modelIdentifier": identifier, **_COMMON, **_MODEL_EXCHANGE})
    cosim = SubElement(root, "CoSimulation", {"modelIdentifier": identifier, **_COMMON, **_CO_SIMULATION})
    variable_step = description.find("CoSimulation").get("canHandleVariableCommunicationStepSize", "false")
    cosim.set("canHandleVariableCommunicationStepSize", variable_step)
    if fixed_step is not None:
        cosim.set("fixedInternalStepSize", repr(float(fixed_step)))
    for name in ("UnitDefinitions", "LogCategories", "DefaultExperiment"):
        if description.find(name) is not None:
            root.append(copy.deepcopy(description.find(name)))
    for category in root.iterfind("LogCategories/Category"):
        category.set("description", category.get("description", "").replace("fmi2", "fmi3"))
    groups = variable_groups(description)
    vr_of_index, index = {}, 1
    for group in groups:
        for _ in group:
            vr_of_index[str(index)] = group[0].get("valueReference")
            index += 1
    variables = SubElement(root, "ModelVariables")  # time: the implicit independent variable (s)
    for group in groups:
        variables.append(_variable(group, vr_of_index))
    indicators = next((g[0].get("valueReference") for g in groups
                       if g[0].get("name").startswith(f"{EVENT_INDICATORS}[")), None)
    root.append(_structure(description, vr_of_index, indicators))
    return root


def config_lines(description: Element) -> list[str]:
    """The lines ``config.h`` of an FMI 3.0 build adds (``fmi3_layer.h``): ``PUS6_FMI_VERSION`` and
    ``MODEL_FMI3_SIZES``, the number of elements of the variable starting at each value reference."""
    sizes = []
    for group in variable_groups(description):
        sizes += [str(len(group))] + ["0"] * (len(group) - 1)
    comment = "/* FMI 3.0 (fmu_src/native/fmi3_description.py): elements of the variable at each value reference. */"
    return [comment, "#define PUS6_FMI_VERSION 3", "#define MODEL_FMI3_SIZES { " + ", ".join(sizes) + " }", ""]


def build_description(identifier: str, c_files: list[str]) -> bytes:
    """``sources/buildDescription.xml`` (FMI 3.0 section 2.5): one C99 build of ``identifier`` from ``c_files``
    (relative to ``sources/``), with the headers beside them and the C maths library."""
    root = Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    configuration = SubElement(root, "BuildConfiguration", {"modelIdentifier": identifier})
    files = SubElement(configuration, "SourceFileSet", {"language": "C99"})
    for name in c_files:
        SubElement(files, "SourceFile", {"name": name})
    SubElement(files, "IncludeDirectory", {"name": "."})
    SubElement(configuration, "Library", {"name": "m", "description": "the C maths library (libm, -lm)"})
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, "utf-8", xml_declaration=False)
