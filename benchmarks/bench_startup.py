"""Start-up: `scarasim fk ...` as a fresh process, median of repeated runs."""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path


def main() -> int:
    exe = str(Path(sys.executable).parent / "scarasim")
    cmds = {"scarasim fk 0.3 0.5 0.01 0.2": [exe, "fk", "0.3", "0.5", "0.01", "0.2"],
            "scarasim ik 0.25 0.15 -0.01 0 --json": [exe, "ik", "0.25", "0.15", "-0.01", "0",
                                                    "--json"],
            "python -c pass (interpreter alone)": [sys.executable, "-c", "pass"]}
    print(f"{'command':<40}{'median [s]':>12}{'min [s]':>10}")
    for name, cmd in cmds.items():
        times = []
        for _ in range(11):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
        print(f"{name:<40}{statistics.median(times):>12.3f}{min(times):>10.3f}")
    print("target: scarasim fk answers in under 0.5 s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
