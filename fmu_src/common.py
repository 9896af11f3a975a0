"""What the three pus6 FMU slave classes share: array variables, units, errors, the XML fix.

This module adapts pythonfmu 0.7.0 and holds no physics. ``build_fmu.py`` copies it into
every FMU under a versioned module name, next to a versioned copy of ``pus6``, so FMUs
built from different pus6 versions never share code in one interpreter.

pythonfmu knows only scalar variables. A vector or matrix quantity ``q`` of shape (6,) or
(6, 3) is exposed element-wise as ``q[1]`` ... ``q[6]`` or ``q[1,1]`` ... ``q[6,3]``
(1-based, FMI "structured" naming), bound to a numpy array attribute of the slave.

Every Real is declared with its unit (per element: a pose 6-vector is m, m, m, rad, rad, rad),
and these declarations are the one table of units both FMU kinds carry: the native build takes
the model description from these classes. A dimensionless quantity has unit ``"1"``; a quantity
whose dimension is not fixed (a gain raised to the law's exponents, a value whose unit depends on
what tripped) is declared with ``unit=None`` and says so in its description. Bounded parameters
and integers carry ``min``/``max`` (docs/fmu-variables.md lists them all).
"""

from __future__ import annotations

import itertools
import math
import traceback
from collections.abc import Callable
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from pus6 import MechanismParameters
from pus6 import __version__ as pus6_version
from pus6.fmi.parameters import DRIVE_FIELDS, actuation_from_values, drive_values
from pus6.hardware.actuation import Actuation
from pus6.model.parameters import UNBOUNDED_STROKE
from pus6.scenario import Scenario

__all__ = [
    "AUTHOR",
    "COPYRIGHT",
    "DRIVE_UNITS",
    "LICENSE",
    "POSE",
    "POSE_ACCELERATION",
    "POSE_JERK",
    "POSE_RATE",
    "WRENCH",
    "Pus6Slave",
    "actuation_of",
    "declare_drive_parameters",
    "declare_mechanism_parameters",
    "element_names",
    "mechanism_parameters_of",
    "scenario_parameter",
]

#: Units of the elements of a pose 6-vector and of its derivatives: translation of P (axes 1-3),
#: then the Euler angles (axes 4-6).
POSE = ("m",) * 3 + ("rad",) * 3
POSE_RATE = ("m/s",) * 3 + ("rad/s",) * 3
POSE_ACCELERATION = ("m/s2",) * 3 + ("rad/s2",) * 3
POSE_JERK = ("m/s3",) * 3 + ("rad/s3",) * 3
#: Units of a wrench 6-vector: force at P, then moment.
WRENCH = ("N",) * 3 + ("N.m",) * 3

#: ``author``, ``license`` and ``copyright`` of every pus6 FMU's model description (the licence
#: is the project's, pyproject.toml); ``version`` is pus6's version.
AUTHOR = "the pus6 developers"
LICENSE = "MIT"
COPYRIGHT = "Copyright (c) 2026 the pus6 developers (MIT licence)"

#: A unit: one for every element, one per element of the last axis, or None for no fixed unit.
Unit = str | tuple[str, ...] | None
#: ``(min, max)`` of a variable; None for no bound on that side.
Limits = tuple[float | None, float | None]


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
        self.version, self.author, self.license, self.copyright = pus6_version, AUTHOR, LICENSE, COPYRIGHT
        self._units: dict[str, str] = {}
        self._limits: dict[str, Limits] = {}
        self._starts: dict[str, float] = {}
        self._depends_on: dict[str, tuple[str, ...]] = {}  # output element -> input arrays it feeds through
        self._arrays: list[str] = []
        self._python_only: set[str] = set()  # elements the native kind does not carry (:meth:`native_xml`)
        self._ready = False

    # ------------------------------------------------------------------ variables
    def declare(
        self,
        name: str,
        value,
        causality: Fmi2Causality,
        variability: Fmi2Variability,
        unit: Unit,
        description: str = "",
        compute: Callable[[], np.ndarray] | None = None,
        depends_on: tuple[str, ...] = (),
        limits: Limits = (None, None),
        python_only: bool = False,
    ) -> None:
        """Create attribute ``name`` (a float array or a float) and register its elements.

        Parameters
        ----------
        name : str
            Attribute and variable name.
        value : float or array_like
            Start value; its shape fixes the variable's shape.
        causality, variability : pythonfmu enums
        unit : str, tuple of str or None
            Unit written into ``modelDescription.xml`` (a key of ``_SI_UNITS``: ``"m"``, ``"N.m"``,
            ``"1"`` for dimensionless): one for every element, a tuple with one per element of the
            last axis (:data:`POSE`, :data:`WRENCH`), or None for a quantity with no fixed unit.
        description : str
            Text for the ``description`` attribute.
        compute : callable, optional
            For an output that depends directly on the current inputs: a function returning
            the whole array, called when the variable is read (the attribute is not used).
        depends_on : tuple of str
            For an output: the input arrays it depends on directly (direct feedthrough); the
            ``dependencies`` written into ``ModelStructure/Outputs`` (default: none).
        limits : (float or None, float or None)
            ``min`` and ``max`` of every element (the variable's unit); None for no bound.
        python_only : bool
            Only the Python kind carries it (declared after every other variable; :meth:`native_xml`).

        Raises
        ------
        ValueError
            If a unit is unknown or a tuple of units does not fit the shape, or a start value
            is outside ``limits``.
        """
        array = np.array(value, dtype=float)
        setattr(self, name, array if array.shape else float(array))
        _check_unit(name, unit, array.shape)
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
            element_unit = unit[index[-1]] if isinstance(unit, tuple) else unit
            if element_unit is not None:
                self._units[element] = element_unit
            self._set_limits(element, limits, None if compute is not None else float(array[index]))
            if compute is None and causality != Fmi2Causality.output:
                self._starts[element] = float(array[index])
            if causality == Fmi2Causality.output:
                self._depends_on[element] = tuple(depends_on)
            if python_only:
                self._python_only.add(element)

    def declare_integer(self, name: str, value: int, description: str, limits: tuple[int, int],
                        variability=Fmi2Variability.fixed) -> None:
        """A scalar Integer parameter ``name`` (an int attribute) that takes ``limits[0]`` .. ``limits[1]``."""
        setattr(self, name, int(value))
        self.register_variable(
            Integer(name, causality=Fmi2Causality.parameter, variability=variability, description=description)
        )
        self._set_limits(name, limits, value)

    def declare_string(self, name: str, value: str, description: str) -> None:
        """A fixed String parameter ``name`` (a str attribute), which only the Python kind carries."""
        setattr(self, name, str(value))
        self.register_variable(
            String(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed, description=description)
        )
        self._python_only.add(name)

    def _set_limits(self, element: str, limits: Limits, start: float | None) -> None:
        """Record ``min``/``max`` of ``element``; a start value outside them is a declaration error."""
        low, high = limits
        if start is not None and ((low is not None and start < low) or (high is not None and start > high)):
            raise ValueError(f"{element}: start value {start!r} is outside [{low}, {high}]")
        if low is not None or high is not None:
            self._limits[element] = limits

    # ------------------------------------------------------------------ XML
    def to_xml(self, model_options: dict[str, str] = dict()) -> Element:  # noqa: B006 (pythonfmu's signature)
        """pythonfmu's XML plus units, limits, output ``dependencies`` and ``ModelStructure/InitialUnknowns``.

        pythonfmu 0.7.0 writes no InitialUnknowns, which ``fmpy.validation`` rejects; every
        output of these FMUs is an initial unknown (computed in initialisation mode). Without
        ``dependencies`` an output would depend on every input (FMI 2.0 section 2.2.8), a
        false algebraic loop for tools; each output lists the inputs named in ``depends_on``.
        ``canHandleVariableCommunicationStepSize`` is :attr:`variable_step`.
        """
        root = super().to_xml(model_options)
        _add_units(root, self._units)
        _add_limits(root, self._limits)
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

    def native_xml(self) -> Element:
        """:meth:`to_xml` without the variables only the Python kind carries (``python_only``), the native
        kind's variables; they come last, so the indices of the others stay.

        Raises
        ------
        ValueError
            If a Python-only variable was declared before another.
        """
        root = self.to_xml()
        variables = root.find("ModelVariables")
        names = [v.get("name") for v in variables]
        kept = len(names) - len(self._python_only)
        if set(names[kept:]) != self._python_only:
            raise ValueError(f"{type(self).__name__}: the Python-only variables {sorted(self._python_only)} must be "
                             "declared after every other")
        for variable in list(variables)[kept:]:
            variables.remove(variable)
        for group in root.find("ModelStructure"):
            for unknown in list(group):
                if int(unknown.get("index")) > kept:
                    group.remove(unknown)
                elif unknown.get("dependencies"):
                    unknown.set("dependencies", " ".join(i for i in unknown.get("dependencies").split()
                                                         if int(i) <= kept))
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
    "m/s3": {"m": 1, "s": -3},
    "rad/s3": {"rad": 1, "s": -3},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "Hz": {"s": -1},
    "N.s/m": {"kg": 1, "s": -1},
    "N/m": {"kg": 1, "s": -2},
    "1/m2": {"m": -2},
    "1/rad2": {"rad": -2},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "J": {"kg": 1, "m": 2, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
    "1": {},
}


def _check_unit(name: str, unit: Unit, shape: tuple[int, ...]) -> None:
    """Raise ``ValueError`` if ``unit`` is not known or a tuple of units does not fit ``shape``."""
    units = unit if isinstance(unit, tuple) else (unit,)
    if isinstance(unit, tuple) and (not shape or len(unit) != shape[-1]):
        raise ValueError(f"{name}: {len(unit)} units {unit} for a variable of shape {shape}")
    unknown = [u for u in units if u is not None and u not in _SI_UNITS]
    if unknown:
        raise ValueError(f"{name}: unknown unit(s) {unknown}; known: {sorted(_SI_UNITS)} (or None for none)")


def _add_limits(root: Element, limits: dict[str, Limits]) -> None:
    """Write ``min``/``max`` of the variables that have them (the type's own notation)."""
    for variable in root.iter("ScalarVariable"):
        low, high = limits.get(variable.get("name"), (None, None))
        typed = variable[0]
        for attribute, bound in (("min", low), ("max", high)):
            if bound is not None:
                typed.set(attribute, str(int(bound)) if typed.tag == "Integer" else repr(float(bound)))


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


#: FMU parameters for the mechanism: field of MechanismParameters -> (unit, description, limits).
MECHANISM_FIELDS: dict[str, tuple[Unit, str, Limits]] = {
    "rail_points": ("m", "rail base point B_i of leg i (slider position 0), world frame", (None, None)),
    "platform_joints": ("m", "S-joint centre a_i^p of leg i relative to P, platform frame", (None, None)),
    "rail_axis": ("1", "unit rail direction s, world frame", (-1.0, 1.0)),
    "link_length": ("m", "link length l (U-joint to S-joint centre)", (0.0, None)),
    "platform_mass": ("kg", "platform mass m_p (centre of mass at P)", (0.0, None)),
    "platform_inertia": ("kg.m2", "platform inertia about P, platform frame", (None, None)),
    "slider_mass": ("kg", "slider mass m_b", (0.0, None)),
    "link_mass": ("kg", "link mass m_l (centre of mass at mid-link)", (0.0, None)),
    "link_inertia_transverse": ("kg.m2", "link inertia about its centre, across the link", (0.0, None)),
    "link_inertia_axial": ("kg.m2", "link inertia about its own axis (spin not modelled)", (0.0, None)),
    "gravity": ("m/s2", "gravitational acceleration, world frame", (None, None)),
    "home_pose": (POSE, "home pose [px, py, pz, alpha, beta, gamma] (m, rad), used to validate reach",
                  (None, None)),
    "payload_mass": ("kg", "payload mass on the platform (0 = none)", (0.0, None)),
    "payload_inertia": ("kg.m2", "payload inertia about its centre of mass, platform frame", (None, None)),
    "payload_com": ("m", "payload centre of mass relative to P, platform frame", (None, None)),
    "stroke_min": ("m", "lower slider stroke limit (-1e3 = unbounded)", (-UNBOUNDED_STROKE, UNBOUNDED_STROKE)),
    "stroke_max": ("m", "upper slider stroke limit (1e3 = unbounded)", (-UNBOUNDED_STROKE, UNBOUNDED_STROKE)),
}


def scenario_parameter(slave: Pus6Slave, name: str, needs_child: bool) -> Scenario:
    """The scenario of ``slave``'s String parameter ``name`` (a scenario file's TOML text); with ``needs_child``
    it must have a ``[child]`` table (raises ``ValueError`` naming the parameter)."""
    scenario = Scenario.from_text(getattr(slave, name), f"parameter {name}")
    if needs_child and scenario.child is None:
        raise ValueError(f"parameter {name}: the scenario has no [child] table")
    return scenario


def declare_mechanism_parameters(slave: Pus6Slave) -> None:
    """Register every mechanism parameter on ``slave`` with the paper's values as start values."""
    paper = MechanismParameters.paper()
    for name, (unit, description, limits) in MECHANISM_FIELDS.items():
        value = getattr(paper, name)
        if name in ("stroke_min", "stroke_max") and not math.isfinite(value):
            value = math.copysign(UNBOUNDED_STROKE, value)
        slave.declare(name, value, Fmi2Causality.parameter, Fmi2Variability.fixed, unit, description, limits=limits)


def mechanism_parameters_of(slave: Pus6Slave) -> MechanismParameters:
    """The validated :class:`MechanismParameters` from the slave's parameter values."""
    values = {name: getattr(slave, name) for name in MECHANISM_FIELDS}
    for name in ("stroke_min", "stroke_max"):
        if abs(values[name]) >= UNBOUNDED_STROKE:
            values[name] = math.copysign(math.inf, values[name])
    return MechanismParameters.paper().replace(**values)


#: FMU parameters of the drive model (docs/actuation.md), used by the plant with ``drives = 1``: field of
#: :class:`pus6.hardware.Actuation` (:data:`pus6.fmi.parameters.DRIVE_FIELDS`) -> (unit, description, limits); the
#: parameter is ``drive_<field>``, of six elements where the field is per actuator. FMI start values are finite
#: (:func:`pus6.fmi.parameters.drive_values`): a limit or bandwidth of ``NO_FORCE_LIMIT`` (0) is none (``inf`` in
#: :class:`~pus6.hardware.Actuation`), an end stop at ``|value| >= UNBOUNDED_STROKE`` (1e3 m) is none.
DRIVE_UNITS: dict[str, tuple[Unit, str, Limits]] = {
    "force_limit": ("N", "peak drive force F_max: the command is clipped to it (0 = none)", (0.0, None)),
    "speed_limit": ("m/s", "slider speed limit v_max of the drive's speed limiter (0 = none)", (0.0, None)),
    "speed_limit_gain": ("N.s/m", "gain K_v of the speed limiter (> 0)", (0.0, None)),
    "stroke_min": ("m", "lower end stop of the sliders: reaching it fails the step (-1e3 = none)",
                   (-UNBOUNDED_STROKE, UNBOUNDED_STROKE)),
    "stroke_max": ("m", "upper end stop of the sliders: reaching it fails the step (1e3 = none)",
                   (-UNBOUNDED_STROKE, UNBOUNDED_STROKE)),
    "current_loop_bandwidth": ("Hz", ("bandwidth f_bw of the current loop, a first-order lag of time constant "
                                      "1 / (2 pi f_bw) (0 = no lag: the force follows the command at once)"),
                               (0.0, None)),
    "coulomb_friction": ("N", "Coulomb friction force F_c of each rail", (0.0, None)),
    "viscous_friction": ("N.s/m", "viscous friction coefficient b of each rail", (0.0, None)),
    "friction_velocity": ("m/s", "velocity scale v_s of the regularised sign tanh(d_dot / v_s) (> 0)", (0.0, None)),
}


def declare_drive_parameters(slave: Pus6Slave) -> None:
    """Register ``drives`` (0 ideal actuators, 1 the drive model) and the ``drive_*`` parameters of
    :data:`DRIVE_UNITS` on ``slave``, with the ideal drives of :class:`pus6.hardware.Actuation` as start values."""
    slave.declare_integer("drives", 0, "drive model between tau and the sliders (docs/actuation.md): 0 ideal "
                          "actuators (the sliders feel tau), 1 the drive_* parameters (co-simulation only)", (0, 1))
    for name, value in drive_values(Actuation()).items():
        unit, description, limits = DRIVE_UNITS[name]
        slave.declare(f"drive_{name}", value, Fmi2Causality.parameter, Fmi2Variability.fixed, unit, description,
                      limits=limits)


def actuation_of(slave: Pus6Slave) -> Actuation:
    """The validated :class:`pus6.hardware.Actuation` of the slave's ``drive_*`` parameter values (raises
    :class:`pus6.errors.ParameterError` naming a bad one)."""
    return actuation_from_values({name: getattr(slave, f"drive_{name}") for name in DRIVE_FIELDS})
