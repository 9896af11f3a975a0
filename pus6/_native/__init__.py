"""The C generated from pus6's kernels, in this process: :mod:`.kernels` writes, compiles, caches and loads
it; :mod:`.call` calls its functions from numba by address."""
