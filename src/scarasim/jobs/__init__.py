"""Work made of many simulations: the drilling job, design studies (sweeps), tuning.

``drilling/`` (job file, cycle plan, run and tolerance checks), ``sweep/`` (study file, plan,
one run, execution in-process / local processes / Dask, result store, progress), ``tune``
(gains by scipy's optimizers over the sweep's runs).  Rule: imports ``common``, ``model``,
``motion`` and ``sim``; not ``engines`` (a sibling), not ``views`` (figures are drawn by the
callers, ``cli``).
"""
