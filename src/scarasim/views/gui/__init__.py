"""The browser tool: a small JSON API over the library and a static page that draws its answers.

``scarasim gui`` starts :func:`scarasim.views.gui.server.make_server` on loopback and opens the page.
The page (static/) holds no model maths: joint positions, tool poses, IK solutions, the
workspace and simulations all come from the API of :mod:`scarasim.views.gui.server`;
:mod:`scarasim.views.gui.transport` carries its requests (the HTTP handler, and a server with
bounded threads, connections and read time-outs).
"""
