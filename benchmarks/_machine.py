"""The machine line every speed benchmark of issue 15 prints: CPU, cores and load."""

from __future__ import annotations

import os


def machine_line() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f
                        if line.startswith("model name")), "unknown CPU")
    except OSError:
        cpu = "unknown CPU"
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    return f"machine: {cpu}, {os.cpu_count()} cores; load average (1, 5, 15 min) {load}"


def cpu_name() -> str:
    """The CPU's model name (from /proc/cpuinfo)."""
    try:
        with open("/proc/cpuinfo") as f:
            return next((line.split(":", 1)[1].strip() for line in f
                         if line.startswith("model name")), "unknown CPU")
    except OSError:
        return "unknown CPU"


def best_of(fn, repeats: int):
    """(smallest wall time of ``repeats`` calls of fn, the last call's return value)."""
    import time

    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out
