"""Build the pus6 FMUs (FMI 2.0 co-simulation) and the SSP that connects them, into the repository's build/.

Usage::

    python build_fmu.py [--kind python|native] [--fmi 2] [--out DIR] [--fmus plant,controller,scenario]
                        [--no-validate] [--docs FILE]

The same build as ``pus6 fmu build`` (the code is :mod:`fmu_src.build`, installed with pus6),
with the default output folders in this repository rather than in the current folder:
``--kind python`` (default) into ``build/fmu``, ``--kind native`` into ``build/fmu-native``.
The names below are those of :mod:`fmu_src.build`, for the tests and benchmarks that use them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fmu_src.build import (
    FMUS,
    LOOP_REFERENCE,
    SSP_PARAMETER_SET,
    SSP_PARAMETERS,
    SSP_STEP,
    build,
    run_build,
    source_tag,
    stage,
    write_plant_inputs,
    write_ssp,
    write_variable_docs,
)
from fmu_src.options import add_build_arguments

__all__ = [
    "FMUS", "LOOP_REFERENCE", "SSP_PARAMETERS", "SSP_PARAMETER_SET", "SSP_STEP", "build", "main", "source_tag", "stage",
    "write_plant_inputs", "write_ssp", "write_variable_docs",
]

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_build_arguments(parser, str(HERE))
    return run_build(parser.parse_args(argv), HERE)


if __name__ == "__main__":
    sys.exit(main())
