"""The physics of the robot, with no I/O beyond reading robot files.

The robot file and its validation (``robot``, presets in ``presets/``), kinematics (``kinematics``
and its compiled batch kernels ``fastkin``, which share ``ik_types``), rigid-body dynamics
(``dynamics``), DC motors and transmissions (``drives``).  Rule: imports only ``common``; never matplotlib.
"""
