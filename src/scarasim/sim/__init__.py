"""The closed loop in time: PD/PID -> voltage clamp -> DC motor -> gears -> rigid body.

The compiled right-hand side and its integrator (``kernel``), ``simulate`` and the kinematic run
with their ``Result`` (``simulation``), many variants at once (``batch``), the summary metrics
(``metrics``), the checks a run passes before it starts (``checks``: settings, inputs, step
budget), results as tables for notebooks (``frames``: pandas, xarray, .mat).  Rule: imports ``common``, ``model`` and ``motion``; never matplotlib.
"""
