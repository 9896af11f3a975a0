"""The mechanism model: parameters, kinematics, forward kinematics, dynamics and conditioning.

The lowest layer of pus6: it knows nothing of trajectories, controllers or runs.
:class:`~pus6.model.mechanism.Mechanism` is the validated façade over the compiled kernels of
:mod:`~pus6.model.kinematics`, :mod:`~pus6.model.forward_kinematics`,
:mod:`~pus6.model.dynamics` and :mod:`~pus6.model.conditioning`;
:mod:`~pus6.model.parameters` holds Table 1 and the payload, :mod:`~pus6.model.rotations`,
:mod:`~pus6.model.small_linalg`, :mod:`~pus6.model.scalar_ops` and :mod:`~pus6.model.vec3`
the allocation-free numerics the kernels share.
"""
