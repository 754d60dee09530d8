"""Independent engines: URDF/MJCF export and the cross-checks against Pinocchio and MuJoCo.

``export`` writes the files; ``verify`` runs the checks (``verify_rigid``: kinematics and
rigid-body dynamics, ``verify_drives``: the closed loop and MuJoCo's dcmotor, on the shared
``verify_base``).  Rule: imports ``common``, ``model``, ``motion`` and ``sim``; not ``jobs`` (a
sibling), not ``views``.  The engines themselves (pinocchio, mujoco) are imported inside the
functions that use them: they are an optional extra.
"""
