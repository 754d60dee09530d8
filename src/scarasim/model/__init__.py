"""The physics of the robot, with no I/O beyond reading robot files.

The robot file's schema and checks (``robot_file``) build the parameters (``parameters``) of a
``Robot`` (``robot``; presets in ``presets/``); kinematics (``kinematics``, its compiled batch
kernels ``fastkin`` and their shared types ``ik_types``), rigid-body dynamics (``dynamics``), DC
motors and transmissions (``drives``).  Rule: imports only ``common``; never matplotlib.
"""
