"""The options of an FMU build, shared by ``pus6 fmu build`` (:mod:`fmu_src.cli`) and the
repository's ``build_fmu.py``; only :mod:`argparse` and :mod:`pathlib`, so that registering the
command loads neither pythonfmu nor fmpy (the build itself: :mod:`fmu_src.build`)."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["DEFAULT_OUT", "FMUS", "add_build_arguments", "fmi_version", "fmu_names"]

#: FMU name -> slave script in fmu_src/ (the class inside gives the model identifier).
FMUS = {"plant": "plant.py", "controller": "controller.py", "scenario": "scenario.py"}

#: Default output folder of each kind, under the folder the command names (``pus6 fmu build``: the current one).
DEFAULT_OUT = {"python": Path("build", "fmu"), "native": Path("build", "fmu-native")}


def fmi_version(text: str) -> int:
    """Parse ``--fmi``: the FMI major version of the FMUs to build, 2 (FMI 2.0) or 3 (FMI 3.0, native kind only)."""
    if text.strip() not in ("2", "3"):
        raise argparse.ArgumentTypeError(f"unknown FMI version {text!r}: choose 2 (FMI 2.0) or 3 (FMI 3.0)")
    return int(text)


def fmu_names(text: str) -> list[str]:
    """Parse ``--fmus``: comma-separated names of :data:`FMUS`."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = sorted(set(names) - set(FMUS))
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"unknown FMU(s) {', '.join(unknown) or repr(text)}; choose from {', '.join(FMUS)}"
        )
    return names


def add_build_arguments(parser: argparse.ArgumentParser, base: str) -> None:
    """The options of an FMU build (``pus6 fmu build``, ``build_fmu.py``); ``base`` names the folder the
    default output folders are in (for the help)."""
    parser.add_argument("--kind", choices=("python", "native"), default="python",
                        help="pythonfmu FMUs (default) or native compiled ones (C, no Python inside; needs gcc)")
    parser.add_argument("--fmi", type=fmi_version, default=2, metavar="{2,3}",
                        help="FMI version of the FMUs: 2 (FMI 2.0, the default) or 3 (FMI 3.0: co-simulation, and "
                             "Model Exchange for the plant; --kind native only)")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help=f"output folder (default {DEFAULT_OUT['python']} in {base}; "
                             f"{DEFAULT_OUT['native']} with --kind native)")
    parser.add_argument("--fmus", type=fmu_names, default=list(FMUS), metavar="NAMES",
                        help=f"comma-separated FMUs to build (default {','.join(FMUS)}); the SSP needs all three")
    parser.add_argument("--no-validate", action="store_true", help="skip fmpy validation")
    parser.add_argument("--docs", type=Path, metavar="FILE", help="also write the variable table (markdown) to FILE")
