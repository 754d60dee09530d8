"""Drawing the browser tool's plots for a 20,000-sample run, in headless Chromium.

One paper-3 run at dt_out = 0.125 ms (about 20,000 samples) is fetched once; then all eight
plots are rebuilt (LinePlot.setData: SVG built and laid out) REPEATS times with min/max
decimation (the page's default) and as many times without it (every sample a polyline point,
the page before issue 20): the peer of the same code in the same page.  Prints the minimum and
median time of each, their ratio, the polyline points drawn, the CPU and the load.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_gui_load import _machine  # noqa: E402

REPEATS = 7
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
        "--disable-background-networking"]

TIME_BUILD = """async (decimate) => {
  const times = [];
  for (let r = 0; r < %d; r++) {
    const t0 = performance.now();
    buildPlotsWith(decimate);
    document.body.getBoundingClientRect();  // layout included
    await new Promise((ok) => requestAnimationFrame(() => ok()));
    times.push(performance.now() - t0);
  }
  const points = [...document.querySelectorAll('.plots polyline')]
    .reduce((n, p) => n + p.getAttribute('points').split(' ').length, 0);
  return {times, points};
}""" % REPEATS

# the page's buildPlots, with the decimation switched on or off for every plot
SETUP = """() => { window.buildPlotsWith = (decimate) => {
  const make = LinePlot.prototype.render;
  LinePlot.prototype.render = function () { this.opts.decimate = decimate; return make.call(this); };
  try { buildPlots(); } finally { LinePlot.prototype.render = make; }
}; }"""


def main() -> None:
    from playwright.sync_api import sync_playwright

    from scarasim import load_robot
    from scarasim.views.gui import server as gui_server

    srv = gui_server.make_server(load_robot("paper"), port=0)
    gui_server.serve_in_thread(srv)
    print(f"machine: {_machine()}")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        page.goto(srv.url)
        page.wait_for_selector("body[data-ready=true]", timeout=30_000)
        page.fill("#sim-dt", "0.12502")
        page.click("#sim-run")
        page.wait_for_function("state.runs.length === 1", timeout=300_000)
        print(f"run: {page.evaluate('state.sim.n_samples')} samples, 8 plots")
        page.evaluate(SETUP)
        results = {}
        for name, decimate in (("decimated (min/max per pixel column)", True),
                               ("every sample (peer)", False)):
            results[name] = page.evaluate(TIME_BUILD, decimate)
        browser.close()
    srv.shutdown()
    for name, r in results.items():
        t = sorted(r["times"])
        print(f"{name:40s} min {t[0]:8.1f} ms   median {t[len(t) // 2]:8.1f} ms   "
              f"{r['points']:7d} polyline points   ({REPEATS} repeats)")
    (dec, peer) = (min(r["times"]) for r in results.values())
    print(f"ratio every sample / decimated (min): {peer / dec:.1f}x")
    print(f"after: load average {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
