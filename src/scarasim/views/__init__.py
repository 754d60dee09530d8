"""What a person looks at: figures, animations, run reports and the browser tool (``gui``).

``plotting`` (a run's figures), ``report`` (a run's files and summary table), ``drill_plotting``
and ``drill_report`` (a drilling job's), ``sweep_plotting`` (a study's), ``animation`` (GIF/MP4)
on ``skeleton`` (the robot's drawn points, shared with the browser page), ``gui`` (server and
static page); ``figures`` makes their matplotlib Figures without pyplot, so importing a view
never changes the backend a notebook chose.  Rule: may import every layer below (``common`` .. ``jobs``, ``engines``); nothing
below imports a view, so the library runs without matplotlib being loaded.
"""
