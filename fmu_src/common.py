"""What the three pus6 FMU slave classes share: array variables, units, errors, the XML fix.

This module adapts pythonfmu 0.7.0 and holds no physics. ``build_fmu.py`` copies it into
every FMU under a versioned module name, next to a versioned copy of ``pus6``, so FMUs
built from different pus6 versions never share code in one interpreter.

pythonfmu knows only scalar variables. A vector or matrix quantity ``q`` of shape (6,) or
(6, 3) is exposed element-wise as ``q[1]`` ... ``q[6]`` or ``q[1,1]`` ... ``q[6,3]``
(1-based, FMI "structured" naming), bound to a numpy array attribute of the slave.
"""

from __future__ import annotations

import itertools
import math
import traceback
from collections.abc import Callable
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

from pus6 import MechanismParameters
from pus6.model.parameters import UNBOUNDED_STROKE

__all__ = ["Pus6Slave", "element_names", "declare_mechanism_parameters", "mechanism_parameters_of"]


def element_names(name: str, shape: tuple[int, ...]) -> list[tuple[str, tuple[int, ...]]]:
    """Structured FMI names of the elements of an array variable, with their numpy index.

    >>> element_names("x", (2,))
    [('x[1]', (0,)), ('x[2]', (1,))]
    """
    if not shape:
        return [(name, ())]
    out = []
    for index in itertools.product(*(range(n) for n in shape)):
        out.append((f"{name}[{','.join(str(i + 1) for i in index)}]", index))
    return out


class Pus6Slave(Fmi2Slave):
    """Base class of the pus6 FMU slaves.

    Subclasses declare arrays with :meth:`declare`, do their work in
    :meth:`initialise` (parameters are final there) and :meth:`step`, and raise any
    exception on bad input: :meth:`exit_initialization_mode` and :meth:`do_step` turn it
    into an ``fmi2Error`` with the message in the FMU log, and never let it reach the host.
    """

    #: The paper's Section 5.2 experiment at the default communication step (docs/fmu.md).
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=50.0, step_size=1e-3)
    #: ``canHandleVariableCommunicationStepSize``: False for a slave that only steps at its period.
    variable_step = True

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._units: dict[str, str] = {}
        self._starts: dict[str, float] = {}
        self._depends_on: dict[str, tuple[str, ...]] = {}  # output element -> input arrays it feeds through
        self._arrays: list[str] = []
        self._ready = False

    # ------------------------------------------------------------------ variables
    def declare(
        self,
        name: str,
        value,
        causality: Fmi2Causality,
        variability: Fmi2Variability,
        unit: str = "",
        description: str = "",
        compute: Callable[[], np.ndarray] | None = None,
        depends_on: tuple[str, ...] = (),
    ) -> None:
        """Create attribute ``name`` (a float array or a float) and register its elements.

        Parameters
        ----------
        name : str
            Attribute and variable name.
        value : float or array_like
            Start value; its shape fixes the variable's shape.
        causality, variability : pythonfmu enums
        unit : str
            SI unit written into ``modelDescription.xml`` (e.g. ``"m"``, ``"N"``).
        description : str
            Text for the ``description`` attribute.
        compute : callable, optional
            For an output that depends directly on the current inputs: a function returning
            the whole array, called when the variable is read (the attribute is not used).
        depends_on : tuple of str
            For an output: the input arrays it depends on directly (direct feedthrough); the
            ``dependencies`` written into ``ModelStructure/Outputs`` (default: none).
        """
        array = np.array(value, dtype=float)
        setattr(self, name, array if array.shape else float(array))
        for element, index in element_names(name, array.shape):
            if compute is not None:
                getter = lambda i=index: float(compute()[i])  # noqa: E731
                setter = None
            elif index:
                getter = lambda n=name, i=index: float(getattr(self, n)[i])  # noqa: E731
                setter = lambda v, n=name, i=index: getattr(self, n).__setitem__(i, v)  # noqa: E731
            else:
                getter = lambda n=name: float(getattr(self, n))  # noqa: E731
                setter = lambda v, n=name: setattr(self, n, float(v))  # noqa: E731
            self.register_variable(
                Real(element, causality=causality, variability=variability, description=description or None,
                     getter=getter, setter=setter)
            )
            if unit:
                self._units[element] = unit
            if compute is None and causality != Fmi2Causality.output:
                self._starts[element] = float(array[index])
            if causality == Fmi2Causality.output:
                self._depends_on[element] = tuple(depends_on)

    def declare_integer(self, name: str, value: int, description: str, variability=Fmi2Variability.fixed) -> None:
        """A scalar Integer parameter ``name`` (an int attribute)."""
        setattr(self, name, int(value))
        self.register_variable(
            Integer(name, causality=Fmi2Causality.parameter, variability=variability, description=description)
        )

    # ------------------------------------------------------------------ XML
    def to_xml(self, model_options: dict[str, str] = dict()) -> Element:  # noqa: B006 (pythonfmu's signature)
        """pythonfmu's XML plus units, output ``dependencies`` and ``ModelStructure/InitialUnknowns``.

        pythonfmu 0.7.0 writes no InitialUnknowns, which ``fmpy.validation`` rejects; every
        output of these FMUs is an initial unknown (computed in initialisation mode). Without
        ``dependencies`` an output would depend on every input (FMI 2.0 section 2.2.8), a
        false algebraic loop for tools; each output lists the inputs named in ``depends_on``.
        ``canHandleVariableCommunicationStepSize`` is :attr:`variable_step`.
        """
        root = super().to_xml(model_options)
        _add_units(root, self._units)
        # pythonfmu writes start values with limited precision (0.12827000000000002 became
        # 0.12827); write every Real start exactly (repr round-trips a double).
        for variable in root.iter("ScalarVariable"):
            start = self._starts.get(variable.get("name"))
            real = variable.find("Real")
            if start is not None and real is not None and real.get("start") is not None:
                real.set("start", repr(start))
        root.find("CoSimulation").set("canHandleVariableCommunicationStepSize", str(self.variable_step).lower())
        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs")
        variables = list(root.find("ModelVariables"))
        for unknown in [] if outputs is None else outputs.findall("Unknown"):
            arrays = self._depends_on[variables[int(unknown.get("index")) - 1].get("name")]
            unknown.set("dependencies", " ".join(
                str(i + 1) for i, v in enumerate(variables)
                if v.get("causality") == "input" and v.get("name").split("[", 1)[0] in arrays
            ))
        if outputs is not None and structure.find("InitialUnknowns") is None:
            unknowns = SubElement(structure, "InitialUnknowns")
            for unknown in outputs.findall("Unknown"):
                SubElement(unknowns, "Unknown", attrib={"index": unknown.get("index")})
        return root

    # ------------------------------------------------------------------ FMI calls
    def exit_initialization_mode(self) -> None:
        self._ready = False
        self._guarded("initialisation", self.initialise)
        self._ready = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        # pythonfmu 0.7.0 turns an exception here into fmi2Fatal (the instance is then dead)
        # and False into fmi2Discard; fmi2Error cannot be returned from Python. Discard keeps
        # the instance usable (the state is unchanged), and the error text is in the log.
        if not self._ready:
            self.log("doStep called but the FMU is not initialised (see the earlier error)", Fmi2Status.error)
            return False
        try:
            self._guarded(f"step at t = {current_time:.9g} s", lambda: self.step(current_time, step_size))
        except _ReportedError:
            return False
        return True

    def _guarded(self, what: str, action: Callable[[], None]) -> None:
        try:
            action()
        except Exception as exc:  # noqa: BLE001 - every failure becomes an FMI error, never a crash
            message = f"{type(self).__name__} {what} failed: {type(exc).__name__}: {exc}"
            self.log(message, Fmi2Status.error)
            self.log("".join(traceback.format_exception(exc)), Fmi2Status.error, category="logAll")
            raise _ReportedError(message) from None

    def initialise(self) -> None:
        """Build the model from the (final) parameters; raise on invalid ones."""
        raise NotImplementedError

    def step(self, current_time: float, step_size: float) -> None:
        """Advance from ``current_time`` by ``step_size`` (s); raise on failure."""
        raise NotImplementedError

    # ------------------------------------------------------------------ helpers
    def check_finite(self, *names: str) -> None:
        """Raise ``ValueError`` naming the first input element that is NaN or inf."""
        for name in names:
            values = np.atleast_1d(getattr(self, name))
            if not np.isfinite(values).all():
                bad = int(np.flatnonzero(~np.isfinite(values))[0])
                raise ValueError(f"input {name}[{bad + 1}] is {values[bad]}")


class _ReportedError(RuntimeError):
    """An error already written to the FMU log; pythonfmu turns it into fmi2Error."""


_SI_UNITS = {
    # unit: (kg, m, s, A, K, mol, cd, rad) exponents for <BaseUnit>
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "s": {"s": 1},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "1": {},
}


def _add_units(root: Element, units: dict[str, str]) -> None:
    """Write ``unit`` attributes and the matching ``UnitDefinitions`` (FMI 2.0 §2.2.2)."""
    used = sorted(set(units.values()))
    if not used:
        return
    definitions = Element("UnitDefinitions")
    for unit in used:
        node = SubElement(definitions, "Unit", attrib={"name": unit})
        exponents = _SI_UNITS[unit]
        if exponents:
            SubElement(node, "BaseUnit", attrib={k: str(v) for k, v in exponents.items()})
    # UnitDefinitions comes before TypeDefinitions/LogCategories in the schema order.
    position = next(i for i, child in enumerate(root) if child.tag in ("LogCategories", "DefaultExperiment",
                                                                       "ModelVariables"))
    root.insert(position, definitions)
    for variable in root.iter("ScalarVariable"):
        unit = units.get(variable.get("name"))
        if unit:
            variable.find("Real").set("unit", unit)


#: FMU parameters for the mechanism: field of MechanismParameters -> (unit, description).
MECHANISM_FIELDS = {
    "rail_points": ("m", "rail base point B_i of leg i (slider position 0), world frame"),
    "platform_joints": ("m", "S-joint centre a_i^p of leg i relative to P, platform frame"),
    "rail_axis": ("1", "unit rail direction s, world frame"),
    "link_length": ("m", "link length l (U-joint to S-joint centre)"),
    "platform_mass": ("kg", "platform mass m_p (centre of mass at P)"),
    "platform_inertia": ("kg.m2", "platform inertia about P, platform frame"),
    "slider_mass": ("kg", "slider mass m_b"),
    "link_mass": ("kg", "link mass m_l (centre of mass at mid-link)"),
    "link_inertia_transverse": ("kg.m2", "link inertia about its centre, across the link"),
    "link_inertia_axial": ("kg.m2", "link inertia about its own axis (spin not modelled)"),
    "gravity": ("m/s2", "gravitational acceleration, world frame"),
    "home_pose": ("", "home pose [px, py, pz, alpha, beta, gamma] (m, rad), used to validate reach"),
    "payload_mass": ("kg", "payload mass on the platform (0 = none)"),
    "payload_inertia": ("kg.m2", "payload inertia about its centre of mass, platform frame"),
    "payload_com": ("m", "payload centre of mass relative to P, platform frame"),
    "stroke_min": ("m", "lower slider stroke limit (-1e3 = unbounded)"),
    "stroke_max": ("m", "upper slider stroke limit (1e3 = unbounded)"),
}


def declare_mechanism_parameters(slave: Pus6Slave) -> None:
    """Register every mechanism parameter on ``slave`` with the paper's values as start values."""
    paper = MechanismParameters.paper()
    for name, (unit, description) in MECHANISM_FIELDS.items():
        value = getattr(paper, name)
        if name in ("stroke_min", "stroke_max") and not math.isfinite(value):
            value = math.copysign(UNBOUNDED_STROKE, value)
        slave.declare(name, value, Fmi2Causality.parameter, Fmi2Variability.fixed, unit, description)


def mechanism_parameters_of(slave: Pus6Slave) -> MechanismParameters:
    """The validated :class:`MechanismParameters` from the slave's parameter values."""
    values = {name: getattr(slave, name) for name in MECHANISM_FIELDS}
    for name in ("stroke_min", "stroke_max"):
        if abs(values[name]) >= UNBOUNDED_STROKE:
            values[name] = math.copysign(math.inf, values[name])
    return MechanismParameters.paper().replace(**values)
