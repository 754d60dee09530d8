"""The figures of docs/control.md and the README's "Servo control": one per controller on
paper-3, tracking error (top) and motor currents (bottom).

Usage: python docs/control_figures.py [OUT_DIR]   (default docs/img)
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import scarasim  # noqa: E402
from scarasim.model.robot import robot_from_dict  # noqa: E402
from scarasim.motion import scenarios  # noqa: E402
from scarasim.sim.simulation import simulate  # noqa: E402

PD = {"kp": [600.0, 1200.0, 3000.0], "kd": [10.0, 30.0, 60.0]}
RUNS = {
    "control_pd_sampled.png": ("PD sampled at 1 kHz, 16-bit encoders, one-sample delay",
                               {**PD, "sample_rate": 1000.0, "encoder_counts": 2 ** 16,
                                "delay": True}),
    "control_cascade.png": ("cascade at 8 kHz (default tuning), 20-bit encoders",
                            {"type": "cascade", "encoder_counts": 2 ** 20}),
    "control_computed_torque.png": ("computed torque on the PD at 8 kHz, model 20 % heavy",
                                    {"type": "computed-torque", **PD,
                                     "model_error": {"scale": 1.2}}),
}


def _user_pd():
    kp, kd = np.array(PD["kp"]), np.array(PD["kd"])

    def law(t, q, qd, i, ref):  # a user's own law: PD plus 2 V per rad/s of reference speed
        r, rd, _ = ref
        return kp * (r - q) + kd * (rd - qd) + 2.0 * rd
    return law


def figure(res, title: str, path: Path) -> None:
    fig, (ax_e, ax_i) = plt.subplots(2, 1, figsize=(7.0, 5.0), sharex=True,
                                     constrained_layout=True)
    t = res.t
    for j, (name, scale, unit) in enumerate((("theta1", 1e3, "mrad"), ("theta2", 1e3, "mrad"),
                                             ("d3", 1e3, "mm"))):
        e = (res[f"q{j + 1}_ref"] - res[f"q{j + 1}"]) * scale
        ax_e.plot(t, e, label=f"{name} ({unit})")
        ax_i.plot(t, res[f"i{j + 1}"], label=f"motor {j + 1}")
    ax_e.set_ylabel("tracking error")
    ax_e.legend(loc="upper right", fontsize=8)
    ax_e.set_title(f"paper-3: {title}", fontsize=10)
    ax_i.set_ylabel("current (A)")
    ax_i.set_xlabel("t (s)")
    ax_i.legend(loc="upper right", fontsize=8)
    for ax in (ax_e, ax_i):
        ax.grid(alpha=0.3)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main() -> int:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).with_name("img")
    out.mkdir(parents=True, exist_ok=True)
    base = scarasim.load_robot("paper")
    ref = scenarios.paper_reference(base, "paper-3")
    for name, (title, controller) in RUNS.items():
        data = base.to_dict()
        data["controller"] = controller
        res = simulate(robot_from_dict(data, source=name), ref)
        figure(res, title, out / name)
        print(name, f"max |e1| = {res.summary['max_tracking_error_theta1_rad']:.3g} rad")
    data = base.to_dict()
    data["controller"] = {**PD, "sample_rate": 2000.0}
    res = simulate(robot_from_dict(data, source="user"), ref, controller=_user_pd())
    figure(res, "a user's Python law (PD + speed feed-forward) at 2 kHz", out / "control_user.png")
    print("control_user.png", f"max |e1| = {res.summary['max_tracking_error_theta1_rad']:.3g} rad")
    return 0


if __name__ == "__main__":
    sys.exit(main())
