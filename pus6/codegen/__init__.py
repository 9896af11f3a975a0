"""C code generated from pus6's own kernels, for the native (compiled) FMUs and the compiled loop.

The kernels of :mod:`pus6.model.kinematics`, :mod:`pus6.model.dynamics`, :mod:`pus6.model.small_linalg` and
:mod:`pus6.control.kernels` are evaluated on CasADi symbols
(:mod:`pus6.codegen.symbolic`); CasADi writes the recorded expression graphs as
dependency-free C99. Nothing here knows about FMI: ``fmu_src/native`` wraps the generated
functions into FMUs, and :mod:`pus6._native.kernels` compiles :mod:`pus6.codegen.loop` for
the compiled in-process loop. Run ``python -m pus6.codegen --help``.
"""


from .writer import generate, generate_all

__all__ = ["generate", "generate_all"]
