"""Hardware between the controller and the mechanism: what the controller measures
(:mod:`pus6.hardware.sensing`) and what the drives apply (:mod:`pus6.hardware.actuation`).

Keep this file free of imports: :mod:`pus6.simulation` imports the sub-modules, which import
:mod:`pus6.mechanism`; importing them here could close an import cycle.
"""
