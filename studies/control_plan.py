"""The runs of the control study (studies/control_study.py) and the linear analysis of its loops.

* :class:`RunSpec` – one closed-loop run of a built-in scenario; :class:`Plan` – every run of
  the sampling, comparison, ablation and bandwidth tables for given run lengths (s);
* the analysis the tables cite: growth rates of error envelopes, the linearised per-axis loop
  (:func:`linear_mode_rate`, :func:`paper_mode`, :func:`input_gain_margin`) and the gains a
  scenario builds (:func:`designed_gains`).

:mod:`control_study` simulates the plan; :mod:`control_render` writes the tables.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from pus6.control import AdeNftsmParameters, DigitalAdeNftsmParameters
from pus6.control.digital import DEFAULT_BANDWIDTH, DEFAULT_DAMPING
from pus6.scenario import CONTROLLER_KINDS, Scenario, load_scenario

DATA_FILE = "control-study.json"
CASES = ("paper-case1", "paper-case2")
CASE_TITLES = {"paper-case1": "case 1, smooth disturbance", "paper-case2": "case 2, 5 N step force for 5 s < t < 6 s"}
#: Sampling periods of the sampling table (s); the first two are run over the short window.
SAMPLING_STEPS = (5e-5, 1e-4, 1e-3, 1e-2)
SHORT_WINDOW_STEPS = (5e-5, 1e-4)
#: Recording step of the continuous-mode runs (s); digital-ade-nftsm designs its gains for it.
CONTINUOUS_RECORDING = 1e-3
#: (mode, step in s) of the comparison's columns.
COMPARISON_SETTINGS = (("continuous", CONTINUOUS_RECORDING), ("sampled", 1e-3), ("sampled", 1e-2))
#: Controller kinds with an adaptive disturbance estimate (the others publish dq_hat = 0).
ESTIMATING_KINDS = ("digital-ade-nftsm", "ade-nftsm")
#: The ablation: case 2 (disturbance steps) at these periods (s).
ABLATION_CASE = "paper-case2"
ABLATION_STEPS = (1e-3, 1e-2)
#: The paper's k2 and k3 given directly to the digital design (no pole placement).
PAPER_K = {"k2": 8.0e5, "k3": 1.0}
_SWITCHES_OFF = {"predict": False, "implicit_reaching": False, "implicit_estimate": False}
PLAIN_ZOH = "pole-placed gains, plain ZOH"
FULL_DESIGN = "full digital design (default)"
#: Pole placements of the bandwidth table (rad/s, -) at period BANDWIDTH_STEP (s).
BANDWIDTHS = (50.0, 80.0, 120.0, 160.0)
DAMPINGS = (0.7, 1.0)
BANDWIDTH_STEP = 1e-2
FULL_DURATION = 50.0  # s
FULL_WINDOW = 20.0  # s
QUICK_DURATION = 1.0  # s
QUICK_WINDOW = 0.5  # s


# ---------------------------------------------------------------------- runs
@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One closed-loop run of a built-in scenario.

    Attributes
    ----------
    case : str
        Built-in scenario name.
    controller : str
        Controller kind (:data:`pus6.scenario.CONTROLLER_KINDS`).
    mode : str
        ``"sampled"`` or ``"continuous"``.
    step : float
        Sampling period (sampled) or recording step (continuous) (s).
    duration : float
        Requested simulated time (s); an unstable run stops earlier.
    gains : tuple of (str, value) pairs
        The controller's gains table (``[controller.<kind>]`` of the scenario); empty for the
        kind's defaults.
    """

    case: str
    controller: str
    mode: str
    step: float
    duration: float
    gains: tuple[tuple[str, Any], ...] = ()

    @property
    def key(self) -> str:
        """Identifier of the run in the data file."""
        gains = "".join(f"|{name}={value}" for name, value in self.gains)
        return f"{self.case}|{self.controller}|{self.mode}|{self.step:g}|{self.duration:g}{gains}"

    @property
    def label(self) -> str:
        where = f"h = {self.step:g} s" if self.mode == "sampled" else "continuous"
        text = f"{self.case} {self.controller} {where}, {self.duration:g} s"
        if self.gains:
            shown = (
                f"{name}={value}" if isinstance(value, bool) else f"{name}={value:g}" for name, value in self.gains
            )
            text += " (" + ", ".join(shown) + ")"
        return text

    def scenario(self, base: Scenario) -> Scenario:
        """``base`` with this run's gains table (the run settings are applied by ``Scenario.run``)."""
        if not self.gains:
            return base
        data = copy.deepcopy(base.data)
        data.setdefault("controller", {})[self.controller] = dict(self.gains)
        return Scenario(data, base.source, base.base_dir, base.text)


@dataclasses.dataclass(frozen=True)
class Plan:
    """The runs of the study for given run lengths (s)."""

    duration: float
    window: float

    def sampling(self, case: str) -> list[RunSpec]:
        """Continuous reference, then the paper's gains under a plain ZOH at each h."""
        runs = [RunSpec(case, "ade-nftsm", "continuous", CONTINUOUS_RECORDING, self.duration)]
        for h in SAMPLING_STEPS:
            length = self.window if h in SHORT_WINDOW_STEPS else self.duration
            runs.append(RunSpec(case, "ade-nftsm", "sampled", h, length))
        return runs

    def comparison(self, case: str) -> list[RunSpec]:
        return [
            RunSpec(case, kind, mode, step, self.duration)
            for kind in CONTROLLER_KINDS
            for mode, step in COMPARISON_SETTINGS
        ]

    def ablation(self) -> list[tuple[str, RunSpec]]:
        """Case 2 at 1 and 10 ms: the digital ingredients switched on one group at a time, with
        the paper's gains and with the pole-placed ones (label, run)."""
        out = []
        for h in ABLATION_STEPS:
            lowered = 0.5 * plain_zoh_k2_limit(AdeNftsmParameters.paper(), h)
            for label, kind, gains in (
                (
                    "paper gains, implicit estimate only",
                    "digital-ade-nftsm",
                    {**PAPER_K, **_SWITCHES_OFF, "implicit_estimate": True},
                ),
                ("paper gains, all three digital ingredients", "digital-ade-nftsm", PAPER_K),
                (f"paper law, plain ZOH, k2 = {lowered:,.0f} (half its ZOH limit)", "ade-nftsm", {"k2": lowered}),
                (PLAIN_ZOH, "digital-ade-nftsm", _SWITCHES_OFF),
                ("pole-placed gains + prediction", "digital-ade-nftsm", {**_SWITCHES_OFF, "predict": True}),
                (
                    "pole-placed gains + implicit reaching and estimate",
                    "digital-ade-nftsm",
                    {**_SWITCHES_OFF, "implicit_reaching": True, "implicit_estimate": True},
                ),
                (FULL_DESIGN, "digital-ade-nftsm", {}),
            ):
                out.append((label, RunSpec(ABLATION_CASE, kind, "sampled", h, self.duration, tuple(gains.items()))))
        return out

    def bandwidth(self, case: str) -> list[tuple[float, float, RunSpec]]:
        """The digital design at 10 ms for other pole placements (omega rad/s, zeta, run); the
        default placement is the comparison's run."""
        out = []
        for omega in BANDWIDTHS:
            for zeta in DAMPINGS:
                default = omega == DEFAULT_BANDWIDTH and zeta == DEFAULT_DAMPING
                gains = () if default else (("bandwidth", omega), ("damping", zeta))
                out.append(
                    (omega, zeta, RunSpec(case, "digital-ade-nftsm", "sampled", BANDWIDTH_STEP, self.duration, gains))
                )
        return out

    def all_runs(self) -> list[RunSpec]:
        """Every distinct run, the tables' shared runs once."""
        runs = [run for case in CASES for run in (*self.sampling(case), *self.comparison(case))]
        runs += [run for _, run in self.ablation()]
        runs += [run for case in CASES for *_, run in self.bandwidth(case)]
        return list({run.key: run for run in runs}.values())

    def envelope_window(self) -> float:
        """Length (s) of the windows over which error envelopes are taken: 1 s, shorter for
        quick runs so that even they have several windows."""
        return min(1.0, self.window / 5.0)


# ---------------------------------------------------------------------- analysis
def growth_rate(env: dict[str, Any], key: str, after: float) -> float | None:
    """Least-squares slope (1/s) of ``log(envelope)`` over the windows starting at or after
    ``after`` (s); None with fewer than three such windows or a zero envelope."""
    starts = np.asarray(env["start_s"], dtype=float)
    values = np.asarray(env[key], dtype=float)
    keep = starts >= after - 1e-9
    if keep.sum() < 3 or np.any(values[keep] <= 0.0):
        return None
    return float(np.polyfit(starts[keep], np.log(values[keep]), 1)[0])


def fit_start(env: dict[str, Any], step_times: Sequence[float]) -> float:
    """Where the growth fit starts (s): after the first window (the initial transient) and
    one second after the last disturbance step inside the run."""
    start = env["window_s"]
    for t in step_times:
        if env["start_s"] and t < env["start_s"][-1]:
            start = max(start, t + 1.0)
    return start


def linear_mode_rate(gains: AdeNftsmParameters, h: float | None) -> float:
    """Decay rate (1/s, > 0 means growth) of the slowest pole of the linearised per-axis loop.

    The model (one axis, ``g = r2 phi2``, ``K = k3 + k4 delta^(k1-1)``, surface linearised to
    ``s = e1 + g e2``): the equivalent control and the reaching law give the error
    acceleration ``w = -e2/g - K s - q + dq``, the estimate obeys ``q' = k2 g s``. Continuous
    (``h`` None): the eigenvalues of that 3-state system ``(e1, e2, q)``. Sampled: ``w``
    held over ``[t, t + h)`` with the exact ZOH step of the double integrator
    (``e1+ = e1 + h e2 + h^2/2 w``, ``e2+ = e2 + h w``) and the explicit-Euler estimate
    ``q+ = q + h k2 g s``; the rate is ``max ln|z| / h`` over the eigenvalues ``z``.
    """
    g = float(gains.r2[0] * gains.phi2[0])
    K = float(gains.k3[0] + gains.k4[0] * gains.delta[0] ** (gains.k1[0] - 1.0))
    k2 = float(gains.k2[0])
    feedback = np.array([-K, -1.0 / g - K * g])  # w = feedback @ [e1, e2] - q
    if h is None:
        A = np.array([[0.0, 1.0, 0.0], [*feedback, -1.0], [k2 * g, k2 * g * g, 0.0]])
        return float(np.max(np.linalg.eigvals(A).real))
    Ad = np.array([[1.0, h], [0.0, 1.0]])
    Bd = np.array([0.5 * h * h, h])
    A = np.zeros((3, 3))
    A[:2, :2] = Ad + np.outer(Bd, feedback)
    A[:2, 2] = -Bd
    A[2, :2] = h * k2 * g * np.array([1.0, g])
    A[2, 2] = 1.0
    return float(np.max(np.log(np.abs(np.linalg.eigvals(A)))) / h)


def plain_zoh_k2_limit(gains: AdeNftsmParameters, h: float) -> float:
    """Largest k2 (1/s^3) for which the plain ZOH of the (s, q) pair is linearly stable at
    period ``h`` (s): pole product ``1 - h g K + h^2 g^2 k2 = 1``, i.e. ``k2 = K / (g h)``."""
    g = float(gains.r2[0] * gains.phi2[0])
    K = float(gains.k3[0] + gains.k4[0] * gains.delta[0] ** (gains.k1[0] - 1.0))
    return K / (g * h)


def input_gain_margin(params: DigitalAdeNftsmParameters, upper: float = 10.0) -> tuple[float, float]:
    """Range of plant input-gain factors kappa (-) keeping the linearised digital loop stable.

    Per axis (``g = r2 phi2``, ``K = k3 + k4 delta^(k1-1)``, ``a = 1/(1 + h g K)``,
    ``b = h g + h^2/2``, ``c = h k2 g``, ``s = e1 + g e2``): the implicit estimate
    ``q = q_prev + c s``, the predicted-surface acceleration ``w = ((a - 1) s - h e2) / b`` and
    the force ``u = w - q`` act on the plant as ``kappa u`` (kappa = 1: exact model; the 5 %
    mass error is kappa = 1/1.05), exact ZOH of the double integrator. Scanned on a log grid
    from 0.01 to ``upper``; ``upper`` itself means "at least".
    """
    p, h = params.gains, params.period
    g = float(p.r2[0] * p.phi2[0])
    K = float(p.k3[0] + p.k4[0] * p.delta[0] ** (p.k1[0] - 1.0))
    a, b, c = 1.0 / (1.0 + h * g * K), h * g + 0.5 * h * h, h * float(p.k2[0]) * g
    S = np.array([1.0, g])
    Ad = np.array([[1.0, h], [0.0, 1.0]])
    Bd = np.array([0.5 * h * h, h])
    Ue = ((a - 1.0) * S - np.array([0.0, h])) / b - c * S

    def stable(kappa: float) -> bool:
        A = np.zeros((3, 3))
        A[:2, :2] = Ad + kappa * np.outer(Bd, Ue)
        A[:2, 2] = -kappa * Bd
        A[2, :2] = c * S
        A[2, 2] = 1.0
        return bool(np.max(np.abs(np.linalg.eigvals(A))) < 1.0)

    grid = np.geomspace(0.01, upper, 1201)
    ok = np.array([stable(k) for k in grid])
    one = int(np.searchsorted(grid, 1.0))
    if not ok[one]:
        return (math.nan, math.nan)
    lo = one
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    hi = one
    while hi < grid.size - 1 and ok[hi + 1]:
        hi += 1
    return float(grid[lo]), float(grid[hi])


def paper_mode(gains: AdeNftsmParameters) -> dict[str, float]:
    """Frequency (rad/s, Hz), damping ratio (-) of the continuous (s, dq_hat) mode and the
    linear stability limit ``h* = K / (r2 phi2 k2)`` (s) of its plain ZOH (the pole product
    ``1 - h g K + h^2 g^2 k2`` of the ``(s, q)`` pair reaches 1)."""
    omega, zeta = gains.linear_mode()
    g = float(gains.r2[0] * gains.phi2[0])
    K = float(gains.k3[0] + gains.k4[0] * gains.delta[0] ** (gains.k1[0] - 1.0))
    return {
        "omega": float(omega[0]),
        "hz": float(omega[0]) / (2 * math.pi),
        "zeta": float(zeta[0]),
        "K": K,
        "h_star": K / (g * float(gains.k2[0])),
    }


def designed_gains(spec: RunSpec) -> Any:
    """The controller of a run as built by the scenario (its gains: ``.params``)."""
    return spec.scenario(load_scenario(spec.case)).controller(spec.controller, spec.step)


def k3_k2(controller: Any) -> tuple[float, float]:
    """``(k3, k2)`` of a controller's gains (first axis; the continuous gains of a digital design)."""
    p = controller.params
    gains = p.gains if isinstance(p, DigitalAdeNftsmParameters) else p
    return float(gains.k3[0]), float(gains.k2[0])
