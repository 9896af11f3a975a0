"""The results do not depend on the CPU's BLAS kernel.

numpy's and numba's matrix products go to OpenBLAS, which picks a kernel for the CPU it runs on (AVX-512,
AVX2, SSE ...), and those kernels sum in different orders: ``T.T @ w`` for 6 x 6 gave other last bits on an
AVX-512 machine than on an AVX2 one, and so did the child runs that used it (the interaction force, the powers).
``OPENBLAS_CORETYPE`` makes this machine take another CPU's kernel: every signal of the runs must be the same
bits under each (the child built-ins in both loops, and a gait run).
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent("""
    import hashlib, sys
    import numpy as np
    from pus6.scenario import load_scenario
    for name in ("gait-td-7y-transparent", "gait-cp-7y-aan", "gait-td-7y-speedup", "gait-td-7y", "paper-case1"):
        for loop in ("python", "compiled"):
            result = load_scenario(name).run(duration=0.25, loop=loop)
            digest = hashlib.sha256()
            for key in sorted(result.signals):
                digest.update(key.encode() + np.ascontiguousarray(result.signals[key]).tobytes())
            print(name, loop, digest.hexdigest())
""")

#: OpenBLAS kernels to compare with the one this CPU picks (``""``); both exist in any x86-64 build.
CORE_TYPES = ("", "Haswell", "Sandybridge")


def _fingerprints(core: str) -> list[str]:
    env = {**os.environ, "OPENBLAS_CORETYPE": core}
    done = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=900,
                          check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout.splitlines()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="OPENBLAS_CORETYPE: x86-64 Linux builds")
def test_every_signal_is_the_same_under_each_blas_kernel():
    runs = {core: _fingerprints(core) for core in CORE_TYPES}
    assert len(runs[""]) == 10
    for core, lines in runs.items():
        assert lines == runs[""], f"OPENBLAS_CORETYPE={core!r} changed: " + ", ".join(
            a.rsplit(" ", 1)[0] for a, b in zip(lines, runs[""]) if a != b)
    # the two loops agree too
    for k in range(0, 10, 2):
        assert runs[""][k].split()[2] == runs[""][k + 1].split()[2]
