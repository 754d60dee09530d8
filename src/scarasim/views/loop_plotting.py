"""Bode plot of one joint's loop (sim/loop_analysis.py): open and closed loop, margins marked."""

from __future__ import annotations

import math

import numpy as np

from ..common.fileio import save_figure
from .figures import new_figure


def bode_figure(report):
    """Magnitude and phase of L(jw) and T(jw) of a :class:`LoopReport`, margins marked."""
    fig, (ax_m, ax_p) = new_figure((7.5, 6.0), nrows=2, sharex=True)
    f = report.freq_hz
    for H, label, style in ((report.open_loop, "open loop L", "-"),
                            (report.closed_loop, "closed loop T = L/(1+L)", "--")):
        ax_m.semilogx(f, 20 * np.log10(np.abs(H)), style, label=label)
        ax_p.semilogx(f, np.degrees(np.unwrap(np.angle(H))), style, label=label)
    ax_m.axhline(0.0, color="0.6", lw=0.8)
    ax_m.axhline(-3.0, color="0.6", lw=0.6, ls=":")
    ax_p.axhline(-180.0, color="0.6", lw=0.8)
    if math.isfinite(report.crossover_hz):
        for ax in (ax_m, ax_p):
            ax.axvline(report.crossover_hz, color="tab:green", lw=0.8, ls=":")
        ax_p.annotate(f"phase margin {report.phase_margin_deg:.1f}°\nat {report.crossover_hz:.3g} Hz",
                      (report.crossover_hz, -180.0 + report.phase_margin_deg),
                      textcoords="offset points", xytext=(8, -34), color="tab:green")
    if math.isfinite(report.phase_crossover_hz):
        ax_m.axvline(report.phase_crossover_hz, color="tab:red", lw=0.8, ls=":")
        ax_m.annotate(f"gain margin {report.gain_margin_db:.1f} dB\nat "
                      f"{report.phase_crossover_hz:.3g} Hz",
                      (report.phase_crossover_hz, -report.gain_margin_db),
                      textcoords="offset points", xytext=(8, -28), color="tab:red")
    ax_m.set_ylabel("magnitude [dB]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [Hz]")
    lo = max(np.min(20 * np.log10(np.abs(report.open_loop))), -120.0)
    ax_m.set_ylim(lo, None)
    ax_p.set_ylim(max(ax_p.get_ylim()[0], -540.0), 45.0)  # a delay's phase falls without end
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", alpha=0.3)
    ax_m.legend(loc="lower left")
    delay = f", delay {report.delay_s * 1e3:.3g} ms" if report.delay_s else ""
    if report.model == "sampled":
        delay = f", sampled at {report.sample_rate_hz:g} Hz"
    bw = f"bandwidth {report.bandwidth_hz:.3g} Hz" if math.isfinite(report.bandwidth_hz) else ""
    ax_m.set_title(f"joint {report.joint} loop at q = "
                   f"({', '.join(f'{v:.3g}' for v in report.pose)}){delay}; {bw}")
    fig.tight_layout()
    return fig


def save_bode(report, path) -> None:
    save_figure(bode_figure(report), path)
