"""Independent engines: URDF/MJCF export and the cross-checks against Pinocchio and MuJoCo.

Rule: imports ``common``, ``model``, ``motion`` and ``sim``; not ``jobs`` (a sibling), not
``views``.  The engines themselves (pinocchio, mujoco) are imported inside the functions that
use them: they are an optional extra.
"""
