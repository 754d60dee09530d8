"""What the robot is asked to do: joint references as functions of time.

The ``Reference`` type and the unlimited references (``reference``: quintic, step, samples,
CSV), profiles within the joint limits (``trajectory``), lines and arcs of the tool through IK
(``cartesian``), the paper's cases (``scenarios``).  Rule: imports ``common`` and ``model``;
never matplotlib.
"""
