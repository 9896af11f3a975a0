"""Evaluate pus6's generated functions (CasADi's evaluation of the recorded graphs) on given inputs.

Run by tests/test_codegen.py in a child process with NUMBA_DISABLE_JIT=1 (the symbolic
evaluation needs the plain-Python kernels):  python codegen_eval.py INPUTS.npz OUTPUTS.npz
INPUTS holds, per function name, an array of shape (N, total input size); OUTPUTS the
concatenated outputs, (N, total output size).
"""

from __future__ import annotations

import sys

import numpy as np

from pus6.codegen.controller import controller_functions
from pus6.codegen.plant import plant_functions
from pus6.codegen.scenario import scenario_functions


def main(inputs_path: str, outputs_path: str) -> None:
    inputs = np.load(inputs_path)
    functions = {f.name(): f for f in [*plant_functions(), *controller_functions(), *scenario_functions()]}
    results = {}
    for name in inputs.files:
        f = functions[name]
        sizes = [f.size1_in(k) for k in range(f.n_in())]
        rows = []
        for row in inputs[name]:
            args, start = [], 0
            for size in sizes:
                args.append(row[start : start + size])
                start += size
            outs = f(*args)
            outs = outs if isinstance(outs, tuple) else (outs,)
            rows.append(np.concatenate([np.array(o, dtype=float).ravel() for o in outs]))
        results[name] = np.array(rows)
    np.savez(outputs_path, **results)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
