"""C headers of the native FMUs written from pus6's Python definitions: no hand-kept copy in C.

* ``mechanism_constants.h`` (plant and controller FMUs): the limits of a pose the native FMUs enforce
  (:data:`pus6.model.mechanism.TRANSMISSION_TOLERANCE`, :data:`~pus6.model.mechanism.EULER_TOLERANCE`,
  :data:`pus6.model.conditioning.CONDITION_WARNING`, :data:`~pus6.model.conditioning.CONDITION_LIMIT`,
  :data:`~pus6.model.conditioning.BOUND_MARGIN`) as macros.
* ``mechanism_rules.h`` (plant and controller FMUs): the checks of
  :class:`pus6.model.parameters.MechanismParameters` (:data:`~pus6.model.parameters.MECHANISM_RULES`)
  as a table, with their tolerances and the FMU value of an unbounded stroke
  (:data:`~pus6.model.parameters.UNBOUNDED_STROKE`); ``fmu_src/native/mechanism_checks.h`` loops over
  it (the finiteness of every value the FMI layer checks when it is set).
* ``drive_constants.h`` (plant FMU, included by ``model_plant.h`` for its state): the length of the drive
  parameters' vector (:data:`pus6.hardware.actuation_kernels.CHAIN_SIZE`) and the ``drive_*`` limit that
  means none (:data:`pus6.control.base.NO_FORCE_LIMIT`).
* ``child_rules.h`` (plant FMU): what every element of the arrays of its ``child_body = 1`` parameters must be
  (:data:`pus6.interaction.coupled.BODY_ARRAYS`), as a table ``model_plant.c`` loops over.
* ``controller_constants.h`` (controller FMU, included by ``model_controller.h`` for its state): the
  longest delay line (:data:`pus6.hardware.sensing.MAX_DELAY_SAMPLES`), the supervisor's status layout
  (:data:`pus6.safety.kernels.STATUS_SIZE`, :data:`~pus6.safety.kernels.ST_FORCE`) and the force limit
  that means none (:data:`pus6.control.base.NO_FORCE_LIMIT`).
* ``controller_config.h`` (controller FMU): the iteration limits of the Newton loops the C model
  runs around generated steps (:data:`pus6.control.kernels.REACHING_ITERATIONS`,
  :data:`~pus6.control.kernels.ACCELERATION_ITERATIONS`, :data:`pus6.hardware.sensing.FK_ITERATIONS`,
  :data:`~pus6.hardware.sensing.FK_TOLERANCE`) and the controller kinds of
  :data:`pus6.control.registry.CONTROLLER_KINDS`: their law IDs (``controller_kind``), the rules of
  their FMU gains (:class:`~pus6.control.registry.GainRule`) and, for a kind with a continuous law,
  its generated functions and where each of its gains comes from; and the rules of the supervisor
  parameters ``supervisor_<field>`` (:data:`pus6.safety.limits.LIMIT_RULES` of the limits the FMU takes
  as parameters), of the assistance parameters ``assistance_<field>``
  (:data:`pus6.interaction.assistance.FMU_RULES`) and the generated assistance step of each mode, force
  source and map. ``fmu_src/native/model_controller.c`` loops over these tables.

``mechanism_rules.h`` and ``controller_config.h`` refer to the FMU's value references (``VR_<name>`` and ``N_<name>`` of the ``config.h`` that
``fmu_src/native/build.py`` writes from the model description) and are included after it.
"""

from __future__ import annotations

import math

from ..control import kernels
from ..control.base import NO_FORCE_LIMIT
from ..control.registry import CONTROLLER_KINDS, ControllerKind, GainRule
from ..hardware import sensing
from ..hardware.actuation_kernels import CHAIN_SIZE
from ..inputs.gait_ramp import CUBE
from ..interaction.assistance import FMU_RULES, FORCE_SOURCES, SQUARE
from ..interaction.coupled import BODY_ARRAYS
from ..model import conditioning, mechanism
from ..model.parameters import (
    DEMANDS,
    MECHANISM_RULES,
    SYMMETRY_TOLERANCE,
    TRIANGLE_TOLERANCE,
    UNBOUNDED_STROKE,
    UNIT_TOLERANCE,
)
from ..safety import kernels as safety_kernels
from ..safety.limits import LIMIT_RULES
from .controller import ASSISTANCE_MODES, assistance_function_name, continuous_laws, force_function_name

__all__ = ["child_rules_header", "mechanism_constants_header", "mechanism_rules_header", "drive_constants_header", "controller_config_header", "controller_constants_header", "kind_macro",
           "DIGITAL_KIND", "SUPERVISOR_PARAMETERS"]

#: The kind whose law the C model writes itself around generated steps (it has no continuous law).
DIGITAL_KIND = "digital-ade-nftsm"
#: The fields of :class:`pus6.safety.SupervisorLimits` the controller FMU takes as parameters
#: ``supervisor_<field>``: not the stroke (the mechanism's, as ``SupervisorLimits.for_mechanism``
#: takes it) nor the e-stop time (the FMU has an ``estop`` input).
SUPERVISOR_PARAMETERS = tuple(r.field for r in LIMIT_RULES if r.field not in ("stroke_min", "stroke_max", "estop_time"))


def _c_name(text: str) -> str:
    """An upper-case C identifier part of ``text`` (``"digital-ade-nftsm"`` -> ``DIGITAL_ADE_NFTSM``)."""
    return "".join(c if c.isalnum() else "_" for c in text).upper()


def _c_string(text: str | None) -> str:
    return "NULL" if text is None else '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_number(value: float | None, missing: float) -> str:
    """A C double: ``value`` exactly (``repr``), infinities as ``INFINITY``; None means ``missing``."""
    value = missing if value is None else float(value)
    if math.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    return repr(value)


def _header(name: str, guard: str, what: str, body: list[str]) -> str:
    return "\n".join([
        f"/* {name}: generated by pus6.codegen (pus6/codegen/headers.py) from {what}; do not edit. */",
        f"#ifndef {guard}", f"#define {guard}", "", "#include <math.h>", "#include <stddef.h>", "", *body,
        "", "#endif", "",
    ])


def mechanism_constants_header() -> str:
    """Text of ``mechanism_constants.h`` (see the module docstring)."""
    limits = (("TRANSMISSION_TOLERANCE", mechanism.TRANSMISSION_TOLERANCE), ("EULER_TOLERANCE", mechanism.EULER_TOLERANCE),
              ("CONDITION_WARNING", conditioning.CONDITION_WARNING), ("CONDITION_LIMIT", conditioning.CONDITION_LIMIT),
              ("BOUND_MARGIN", conditioning.BOUND_MARGIN))
    body = [f"#define PUS6_{name} {float(value)!r}" for name, value in limits]
    return _header("mechanism_constants.h", "MECHANISM_CONSTANTS_H", "pus6's limits of a pose", body)


def drive_constants_header() -> str:
    """Text of ``drive_constants.h`` (see the module docstring)."""
    body = [
        "/* pus6.hardware.actuation_kernels.CHAIN_SIZE: the drive parameters' vector (chain_vector). */",
        f"#define PUS6_DRIVE_CHAIN_SIZE {CHAIN_SIZE}",
        "/* pus6.control.base.NO_FORCE_LIMIT: a drive_force_limit, drive_speed_limit or drive_current_loop_bandwidth",
        " * that means none. */",
        f"#define PUS6_NO_DRIVE_LIMIT {NO_FORCE_LIMIT!r}",
    ]
    return _header("drive_constants.h", "DRIVE_CONSTANTS_H", "pus6's drive model", body)


def mechanism_rules_header() -> str:
    """Text of ``mechanism_rules.h`` (see the module docstring)."""
    rows = []
    for rule in MECHANISM_RULES:
        other = (_c_string(rule.other), f"VR_{rule.other}") if rule.other else ("NULL", "0")
        rows.append(f'    {{"{rule.field}", VR_{rule.field}, N_{rule.field}, PUS6_DEMAND_{_c_name(rule.demand)}, '
                    f'{other[0]}, {other[1]}, {_c_string(rule.subject or None)}}}')
    body = [
        "/* pus6.model.parameters: the tolerances of its checks. */",
        f"#define PUS6_UNIT_TOLERANCE {UNIT_TOLERANCE!r}",
        f"#define PUS6_SYMMETRY_TOLERANCE {SYMMETRY_TOLERANCE!r}",
        f"#define PUS6_TRIANGLE_TOLERANCE {TRIANGLE_TOLERANCE!r}",
        "/* pus6.model.parameters.UNBOUNDED_STROKE: the FMU value (m) of an unbounded stroke (|value| >= it: none). */",
        f"#define PUS6_UNBOUNDED_STROKE {UNBOUNDED_STROKE!r}",
        "",
        "/* What a rule demands (pus6.model.parameters.DEMANDS). */",
        "enum { " + ", ".join(f"PUS6_DEMAND_{_c_name(d)}" for d in DEMANDS) + " };",
        "",
        "/* One check of a mechanism parameter: its name, value reference and number of elements, the demand,",
        " * for \"below\" the parameter it must be less than, and what the message calls the pair. */",
        "typedef struct {",
        "    const char *name;",
        "    int vr, size, demand;",
        "    const char *other;",
        "    int other_vr;",
        "    const char *subject;",
        "} Pus6MechanismRule;",
        "",
        "/* pus6.model.parameters.MECHANISM_RULES in order (fmi2SetReal refuses values that are not finite). */",
        "static const Pus6MechanismRule PUS6_MECHANISM_RULES[] = {",
        ",\n".join(rows),
        "};",
        f"#define PUS6_N_MECHANISM_RULES {len(rows)}",
    ]
    return _header("mechanism_rules.h", "PUS6_MECHANISM_RULES_H", "pus6.model.parameters", body)


def child_rules_header() -> str:
    """Text of ``child_rules.h`` (plant FMU): :data:`pus6.interaction.coupled.BODY_ARRAYS` as a C table, the
    checks of the plant's ``child_body = 1`` parameters (every element)."""
    demands = {"positive": "PUS6_BODY_POSITIVE", "non-negative": "PUS6_BODY_NON_NEGATIVE", "finite": "PUS6_BODY_FINITE"}
    rows = [f'    {{"{name}", VR_{name}, N_{name}, {demands[demand]}, "{demand}"}}' for name, demand in BODY_ARRAYS.items()]
    body = [
        "/* What every element of a child_body array must be (pus6.interaction.coupled.BODY_ARRAYS). */",
        "enum { " + ", ".join(demands.values()) + " };",
        "",
        "typedef struct {",
        "    const char *name;",
        "    int vr, size, demand;",
        "    const char *words;",
        "} Pus6BodyRule;",
        "",
        "/* In the order of the arrays the generated plant_child_step_<map> takes after dt. */",
        "static const Pus6BodyRule PUS6_BODY_RULES[] = {",
        ",\n".join(rows),
        "};",
        f"#define PUS6_N_BODY_RULES {len(rows)}",
    ]
    return _header("child_rules.h", "PUS6_CHILD_RULES_H", "pus6.interaction.coupled", body)


def kind_macro(kind: ControllerKind) -> str:
    """The C name of a kind's law ID, e.g. ``PUS6_KIND_COMPUTED_TORQUE``."""
    return f"PUS6_KIND_{_c_name(kind.name)}"


def _rule_row(kind: ControllerKind, rule: GainRule) -> str:
    """One ``Pus6GainRule`` initialiser: the FMU parameter ``<prefix>_<gain>`` and the rule's data."""
    name = f"{kind.prefix}_{rule.name}"
    other = f"{kind.prefix}_{rule.above}" if rule.above is not None else None
    return (f'    {{"{name}", "{rule.name}", VR_{name}, {_c_number(rule.lower, -math.inf)}, '
            f'{_c_number(rule.upper, math.inf)}, {int(rule.lower_inclusive or rule.lower is None)}, '
            f'{int(rule.upper_inclusive or rule.upper is None)}, {_c_string(other)}, {_c_string(rule.above)}, '
            f'{f"VR_{other}" if other else 0}, {_c_string(rule.why)}}}')


def _law_rows(kind: ControllerKind, function: str) -> list[str]:
    """The ``Pus6Law`` of a kind with a continuous law calling the generated ``<function>_<map>``."""
    law = kind.law
    sources = [f"{{-1, {_c_number(law.fixed[g], 0.0)}}}" if g in law.fixed else f"{{VR_{kind.prefix}_{g}, 0.0}}"
               for g in law.gains]
    return [
        f"static const Pus6Law PUS6_LAW_{_c_name(kind.name)} = {{",
        f"    {function}_exact, {function}_exact_work, {function}_paper, {function}_paper_work,",
        f"    {int(law.estimate)}, {int(law.adaptive)}, {len(law.gains)}, {{{', '.join(sources)}}}",
        "};",
    ]


#: The C types of ``controller_config.h``'s tables.
_CONTROLLER_TYPES = (
    "/* A rule of pus6's gain validation (pus6.control._validation.GainRule) on the 6-vector FMU parameter",
    " * `name` (the gain `gain`): every element finite and in (lower, upper), a bound allowed when inclusive;",
    " * with `other`, greater than that parameter's element (the gain `other_gain`), because `why`. */",
    "typedef struct {",
    "    const char *name, *gain;",
    "    int vr;",
    "    double lower, upper;",
    "    int lower_inclusive, upper_inclusive;",
    "    const char *other, *other_gain;",
    "    int other_vr;",
    "    const char *why;",
    "} Pus6GainRule;",
    "",
    "/* Where a law's gain comes from: the FMU parameter at value reference vr, or (vr < 0) `value` on every axis. */",
    "typedef struct {",
    "    int vr;",
    "    double value;",
    "} Pus6LawGain;",
    "",
    "/* A continuous law (pus6.control.registry.ContinuousLaw): its generated functions of both Euler-rate maps,",
    " * taking x, x_dot, x_d, x_d_dot, x_d_ddot, [the estimate,] the gains and the mechanism; returning tau, parts,",
    " * s, e1, e2[, the estimate's derivative]. `adaptive`: the estimate is the state, advanced by euler_step. */",
    "typedef struct {",
    "    pus6_generated exact;",
    "    pus6_generated_work exact_work;",
    "    pus6_generated paper;",
    "    pus6_generated_work paper_work;",
    "    int estimate, adaptive, n_gains;",
    "    Pus6LawGain gains[PUS6_MAX_LAW_GAINS];",
    "} Pus6Law;",
    "",
    "/* A pus6.safety.limits.LimitRule on the FMU parameter of field `name` (`size` elements from value",
    " * reference vr; `axes`: a 6-vector, named [i] in messages): every element a number, finite when `finite`,",
    " * >= lower (> lower when `strict`), <= upper; else the message says it must be `need`. With at_most_vr >= 0",
    " * (a scalar): no greater than the value there, the field `at_most`'s. */",
    "typedef struct {",
    "    const char *name;",
    "    int vr, size, axes;",
    "    double lower;",
    "    int strict, finite;",
    "    const char *need;",
    "    double upper;",
    "    int at_most_vr;",
    "    const char *at_most;",
    "} Pus6LimitRule;",
    "",
    "/* A kind: the rules of its FMU gains in pus6's order, and its continuous law (NULL: the digital ADE-NFTSM). */",
    "typedef struct {",
    "    const Pus6GainRule *rules;",
    "    int n_rules;",
    "    const Pus6Law *law;",
    "} Pus6Kind;",
)


def _limit_rows(rules, prefix: str) -> list[str]:
    """The ``Pus6LimitRule`` initialisers of ``rules`` (:class:`pus6.safety.limits.LimitRule`) on the FMU
    parameters ``<prefix>_<field>``."""
    rows = []
    for rule in rules:
        name = f"{prefix}_{rule.field}"
        at_most = f"VR_{prefix}_{rule.at_most}" if rule.at_most is not None else "-1"
        rows.append(f'    {{"{rule.field}", VR_{name}, N_{name}, {int(rule.axes)}, {_c_number(rule.lower, -math.inf)}, '
                    f'{int(rule.strict)}, {int(rule.finite)}, {_c_string(rule.need)}, '
                    f'{_c_number(rule.upper, math.inf)}, {at_most}, {_c_string(rule.at_most)}}}')
    return rows


def _assistance_steps() -> list[str]:
    """The generated assistance steps: ``PUS6_ASSISTANCE_STEPS[mode - 1]``, ``PUS6_ASSISTANCE_FORCES[source][exact]``,
    the mode codes and the exponents the kernels take at run time."""
    def entry(name: str) -> str:
        return f"{{{name}, {name}_work}}"

    modes = sorted(ASSISTANCE_MODES)
    if modes != list(range(1, len(modes) + 1)):
        raise ValueError(f"the assistance modes with a generated step must be coded 1..n, got {modes}")
    forces = [f"    {{{entry(force_function_name(source, False))}, {entry(force_function_name(source, True))}}}"
              for source in FORCE_SOURCES]
    return [
        "", "/* pus6.interaction.assistance_kernels.MODE_CODES of the modes with a generated assistance step. */",
        *[f"#define PUS6_ASSISTANCE_{ASSISTANCE_MODES[code].upper()} {code}" for code in modes],
        f"#define PUS6_N_ASSISTANCE_MODES {len(modes)}",
        f"#define PUS6_N_FORCE_SOURCES {len(FORCE_SOURCES)}  /* pus6.interaction.assistance.FORCE_SOURCES */",
        f"#define PUS6_RAMP_CUBE {CUBE!r}  /* pus6.inputs.gait_ramp.CUBE */",
        f"#define PUS6_SQUARE {SQUARE!r}  /* pus6.interaction.assistance.SQUARE */",
        "typedef struct {", "    pus6_generated f;", "    pus6_generated_work work;", "} Pus6Generated;",
        "/* [mode - 1]: assistance_<mode> (pus6.codegen.controller). */",
        "static const Pus6Generated PUS6_ASSISTANCE_STEPS[PUS6_N_ASSISTANCE_MODES] = {",
        ",\n".join(f"    {entry(assistance_function_name(code))}" for code in modes), "};",
        "/* [assistance_force_source][exact]: assistance_force_<source>_<map> (pus6.codegen.controller). */",
        "static const Pus6Generated PUS6_ASSISTANCE_FORCES[PUS6_N_FORCE_SOURCES][2] = {", ",\n".join(forces), "};",
    ]


def controller_config_header() -> str:
    """Text of ``controller_config.h`` (see the module docstring).

    Raises
    ------
    ValueError
        For a kind other than the digital ADE-NFTSM without a continuous law (the C model has no
        law to call for it).
    """
    functions = {law.kernel: name for name, law in continuous_laws().items()}
    kinds = list(CONTROLLER_KINDS.values())
    body = [
        "#include \"casadi_call.h\"",
        "#include \"controller_generated.h\"",
        "",
        "/* pus6.control.kernels: the most Newton steps of the digital law's loops around the generated steps. */",
        f"#define PUS6_REACHING_ITERATIONS {kernels.REACHING_ITERATIONS}",
        f"#define PUS6_ACCELERATION_ITERATIONS {kernels.ACCELERATION_ITERATIONS}",
        "/* pus6.hardware.sensing: the forward kinematics of the encoder readings. */",
        f"#define PUS6_FK_ITERATIONS {sensing.FK_ITERATIONS}",
        f"#define PUS6_FK_TOLERANCE {sensing.FK_TOLERANCE!r}",
        "",
        "/* controller_kind: the law IDs of pus6.control.registry.CONTROLLER_KINDS. */",
        "enum { "
        + ", ".join([*(f"{kind_macro(k)} = {i}" for i, k in enumerate(kinds)), f"PUS6_N_KINDS = {len(kinds)}"])
        + " };",
        "",
        f"#define PUS6_MAX_LAW_GAINS {max([len(k.law.gains) for k in kinds if k.law is not None] + [1])}",
        *_CONTROLLER_TYPES,
    ]
    entries = []
    for kind in kinds:
        rules = f"PUS6_RULES_{_c_name(kind.name)}"
        body += ["", f"/* {kind.name} ({kind.parameters.__name__}) */", f"static const Pus6GainRule {rules}[] = {{",
                 ",\n".join(_rule_row(kind, rule) for rule in kind.rules), "};"]
        if kind.law is not None:
            body += _law_rows(kind, functions[kind.law.kernel])
        elif kind.name != DIGITAL_KIND:
            raise ValueError(f"controller kind {kind.name!r} has no continuous law: the native controller FMU has no "
                             "law to call for it")
        law = f"&PUS6_LAW_{_c_name(kind.name)}" if kind.law is not None else "NULL"
        entries.append(f"    {{{rules}, {len(kind.rules)}, {law}}}")
    body += ["", "static const Pus6Kind PUS6_KINDS[PUS6_N_KINDS] = {", ",\n".join(entries), "};"]
    rules = {rule.field: rule for rule in LIMIT_RULES}
    body += ["", "/* pus6.safety.limits.LIMIT_RULES of the supervisor parameters (SUPERVISOR_PARAMETERS), in order. */",
             "static const Pus6LimitRule PUS6_SUPERVISOR_RULES[] = {",
             ",\n".join(_limit_rows([rules[f] for f in SUPERVISOR_PARAMETERS], "supervisor")), "};",
             f"#define PUS6_N_SUPERVISOR_RULES {len(SUPERVISOR_PARAMETERS)}"]
    body += ["", "/* pus6.interaction.assistance.FMU_RULES of the assistance parameters assistance_<field>, in order. */",
             "static const Pus6LimitRule PUS6_ASSISTANCE_RULES[] = {", ",\n".join(_limit_rows(FMU_RULES, "assistance")),
             "};", f"#define PUS6_N_ASSISTANCE_RULES {len(FMU_RULES)}"]
    body += _assistance_steps()
    return _header("controller_config.h", "PUS6_CONTROLLER_CONFIG_H", "pus6.control.registry and its constants", body)


def controller_constants_header() -> str:
    """Text of ``controller_constants.h`` (see the module docstring): macros only, since the FMI layer
    includes it too (through ``model_controller.h``)."""
    body = [
        "/* pus6.hardware.sensing.MAX_DELAY_SAMPLES: the longest computation delay (samples) of feedback 1. */",
        f"#define PUS6_MAX_DELAY_SAMPLES {sensing.MAX_DELAY_SAMPLES}",
        "/* pus6.safety.kernels: the size of the supervisor's status and where it keeps the last forces. */",
        f"#define PUS6_SUPERVISOR_STATUS_SIZE {safety_kernels.STATUS_SIZE}",
        f"#define PUS6_SUPERVISOR_FORCE {safety_kernels.ST_FORCE}",
        "/* pus6.control.base.NO_FORCE_LIMIT: the force_limit[i] (N) that means none. */",
        f"#define PUS6_NO_FORCE_LIMIT {NO_FORCE_LIMIT!r}",
    ]
    return _header("controller_constants.h", "PUS6_CONTROLLER_CONSTANTS_H", "pus6's constants", body)
