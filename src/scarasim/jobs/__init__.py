"""Work made of many simulations: the drilling job, design studies (sweeps), tuning.

Rule: imports ``common``, ``model``, ``motion`` and ``sim``; not ``engines`` (a sibling), not
``views`` (figures are drawn by the callers, ``cli``).
"""
