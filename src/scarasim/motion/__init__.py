"""What the robot is asked to do: joint references as functions of time.

Piecewise-polynomial references (``reference``) and the profiles within the rate limits
(``trajectory``, which re-exports ``reference``), lines and arcs of the tool through IK
(``cartesian``), the paper's cases (``scenarios``).  Rule: imports ``common`` and
``model``; never matplotlib.
"""
