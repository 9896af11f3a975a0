"""The child in the loop under the drives: the three child built-ins with ideal actuators and with drives.

Runs each of ``gait-td-7y-transparent``, ``gait-cp-7y-aan`` and ``gait-td-7y-speedup`` as built (ideal
actuators), with the example drives of ``gait-td-7y`` (its ``[actuation]`` table: docs/actuation.md) and,
with ``--friction-velocity V``, with those drives at another velocity scale of their Coulomb friction,
with ``--admittance-scale F``, with those drives and the assistance's admittance mass and damping F times
the scenario's (the admittance modes), with ``--friction-compensation C``, with those drives feeding
forward the share C of their friction (``[actuation] friction_compensation``), and prints one Markdown table row per run (docs/assistance.md, "Drives with the child"): how far it ran, the
interaction force and moment the child feels (RMS, peak), how far the child moved from where it would be
without the robot, the platform's largest tracking error and the friction's dissipated energy. With
``--estop T`` it then runs each built-in under the example drives with a feed-forward of 0.8 and their own
stop (``safe_stop = "always"``) after an e-stop at ``T`` s, and prints a second table: when the brakes
clamped, how far the platform moved from the trip to rest, the interaction force before and after the trip,
the brakes' largest reaction against their holding force and how far the child was from where it would be
alone after the trip.

``python studies/child_drives.py`` (one process; the runs with drives take the Python loop, a few
minutes in all); ``--duration S`` shortens every run.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import tomllib

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from pus6.results.interaction_metrics import interaction_metrics
from pus6.scenario import BUILTIN_DIR, load_scenario
from pus6.sweeps.spec import apply_values

#: The child built-ins, in the order of the table.
BUILTINS = ("gait-td-7y-transparent", "gait-cp-7y-aan", "gait-td-7y-speedup")


def example_drives() -> dict[str, object]:
    """``gait-td-7y``'s ``[actuation]`` table as overrides (``actuation.<key>``): the example drives."""
    table = tomllib.loads((BUILTIN_DIR / "gait-td-7y.toml").read_text(encoding="utf-8"))["actuation"]
    return {f"actuation.{key}": value for key, value in table.items()}


def scaled_admittance(assistance, scale: float) -> dict[str, object]:
    """The overrides that make the admittance's mass and damping of ``assistance`` (a scenario's
    :class:`pus6.interaction.AssistanceParameters`) ``scale`` times its own."""
    return {"assistance.admittance_mass": [scale * v for v in assistance.admittance_mass],
            "assistance.admittance_damping": [scale * v for v in assistance.admittance_damping]}


def row(name: str, label: str, overrides: dict[str, object]) -> str | None:
    """One table row: scenario ``name`` with ``overrides`` (``scale``: :func:`scaled_admittance`), labelled
    ``label``; None for a scaled admittance on a scenario in position mode."""
    overrides = dict(overrides)
    scale = overrides.pop("scale", None)
    built = load_scenario(name)
    if scale is not None:
        assistance = built.child.assistance
        if assistance.mode == "position":
            return None
        overrides.update(scaled_admittance(assistance, scale))
    scenario = apply_values(built, overrides)
    result = scenario.run()
    metrics = interaction_metrics(result, scenario.child)
    error = np.abs(result.signals["x"] - result.signals["x_d"])
    ran = (f"{result.time[-1]:g} s" if result.stable
           else f"stopped at {result.time[-1]:.3f} s ({result.failure.split(' at t =')[0]})")
    loss = result.signals["friction_loss"][-1].sum() if "friction_loss" in result.signals else 0.0
    cells = [
        f"`{name}`", label, result.loop, ran,
        f"{metrics['interaction_force_rms_N']:.2f}", f"{metrics['interaction_force_peak_N']:.2f}",
        f"{metrics['interaction_moment_rms_Nm']:.3f}",
        f"{metrics['child_deviation_max_mm']:.2f} mm, {metrics['child_deviation_max_deg']:.2f}°",
        f"{error[:, :3].max() * 1e3:.2f} mm, {np.degrees(error[:, 3:].max()):.2f}°", f"{loss:.2f}",
    ]
    return "| " + " | ".join(cells) + " |"


def stop_row(name: str, overrides: dict[str, object], estop: float) -> str:
    """One row of the e-stop table (module docstring): scenario ``name`` with ``overrides`` and an e-stop at
    ``estop`` (s), the drives stopping on their own."""
    scenario = apply_values(load_scenario(name), {**overrides, **STOPPING, "supervisor.estop_time": estop})
    result = scenario.run()
    signals, event = result.signals, result.supervisor_event
    if event is None:
        return f"| `{name}` | {result.loop} | no trip ({result.failure or 'ran to the end'}) | | | | | |"
    held = (signals["d_dot"] == 0.0).all(axis=1) & (signals["tau_applied"] == 0.0).all(axis=1)
    after = result.time >= event.time
    clamped = result.time[np.argmax(held)] if held.any() else float("nan")
    travel = np.abs(signals["x"][after] - signals["x"][after][0]).max(axis=0)
    force = np.linalg.norm(signals["f_int"][:, :3], axis=1)
    reaction = np.abs(signals["friction"][held]).max() if held.any() else float("nan")
    apart = np.abs(signals["y"][after] - signals["y_free"][after]).max(axis=0)
    cells = [
        f"`{name}`", result.loop, f"{event.time:.3f} s ({event.reason})",
        f"{clamped:.3f} s" if held.any() else "never", f"{travel[:3].max() * 1e3:.2f} mm, {np.degrees(travel[3:].max()):.2f}°",
        f"{force[~after].max():.2f} / {force[after].max():.2f}",
        f"{reaction:.1f} of {scenario.actuation.brake_force.min():.0f}",
        f"{apart[:3].max() * 1e3:.2f} mm, {np.degrees(apart[3:].max()):.2f}°",
    ]
    return "| " + " | ".join(cells) + " |"


#: The drives of the e-stop table: the example drives with a feed-forward of 0.8, stopping on their own.
STOPPING = {"actuation.friction_compensation": 0.8, "actuation.safe_stop": "always"}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=None, help="seconds per run (default: each built-in's)")
    parser.add_argument("--friction-velocity", type=float, action="append", default=[], metavar="V",
                        help="also run the drives with this velocity scale of their Coulomb friction (m/s; repeatable)")
    parser.add_argument("--admittance-scale", type=float, action="append", default=[], metavar="F",
                        help="also run the drives with the admittance's mass and damping F times the scenario's "
                             "(repeatable)")
    parser.add_argument("--friction-compensation", type=float, action="append", default=[], metavar="C",
                        help="also run the drives feeding forward this share of their friction (0 to 1; repeatable)")
    parser.add_argument("--estop", type=float, default=None, metavar="T",
                        help="then the e-stop table: an e-stop at T s (> 0), the drives stopping on their own")
    args = parser.parse_args(argv)
    if args.duration is not None and not args.duration > 0:
        parser.error(f"--duration must be > 0 s, got {args.duration}")
    for option, values in (("--friction-velocity", args.friction_velocity), ("--admittance-scale", args.admittance_scale)):
        for value in values:
            if not value > 0:
                parser.error(f"{option} must be > 0, got {value}")
    for value in args.friction_compensation:
        if not 0 < value <= 1:
            parser.error(f"--friction-compensation must be a share in (0, 1], got {value}")
    if args.estop is not None and not args.estop > 0:
        parser.error(f"--estop must be a time > 0 s, got {args.estop}")
    base = {} if args.duration is None else {"duration": args.duration}
    drives = example_drives()
    variants = [("ideal actuators", {}), ("example drives", drives)]
    variants += [(f"example drives, v_s = {value * 1e3:g} mm/s", {**drives, "actuation.friction_velocity": value})
                 for value in args.friction_velocity]
    variants += [(f"example drives, admittance x{value:g}", {**drives, "scale": value}) for value in args.admittance_scale]
    variants += [(f"example drives, friction feed-forward {value:g}", {**drives, "actuation.friction_compensation": value})
                 for value in args.friction_compensation]
    print("| run | actuators | loop | ran | force RMS (N) | force peak (N) | moment RMS (N m) | child moved | "
          "platform error | friction loss (J) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in BUILTINS:
        for label, overrides in variants:
            line = row(name, label, {**base, **overrides})
            if line is not None:
                print(line, flush=True)
    if args.estop is not None:
        print("\n| run | loop | trip | brakes clamp | platform moved after the trip | interaction force before / "
              "after the trip, peak (N) | brakes' largest reaction (N) of their holding force | child from where it "
              "would be alone, after the trip |")
        print("|---|---|---|---|---|---|---|---|")
        for name in BUILTINS:
            print(stop_row(name, {**base, **drives}, args.estop), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
