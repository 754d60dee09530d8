"""The ground floor: what every layer uses and nothing of the physics.

Errors a user can cause (``errors``), atomic output files (``fileio``), the compile switches
(``jit``).  Rule: imports nothing else of scarasim.
"""
