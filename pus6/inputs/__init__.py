"""What drives a run from outside: reference trajectories, children's gait cycles, disturbances.

Pure functions of time (:mod:`~pus6.inputs.trajectories`, :mod:`~pus6.inputs.gait`,
:mod:`~pus6.inputs.disturbances`); they know nothing of the mechanism, so controllers, the
loops, the code generator and the scenario reader all build on them.
"""
