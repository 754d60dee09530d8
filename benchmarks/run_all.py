"""`make bench`: every benchmark in turn, each printing its own table."""

from __future__ import annotations

import platform
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).parent
SCRIPTS = ["bench_startup.py", "bench_kinematics.py", "bench_batch.py", "bench_closed_loop.py",
           "bench_gui_load.py", "bench_sweep.py", "bench_output.py"]


def main() -> int:
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo")
                if line.startswith("model name")), platform.processor())
    import os

    print(f"machine: {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}")
    status = 0
    for script in SCRIPTS:
        print(f"\n== {script} ==", flush=True)
        status |= subprocess.call([sys.executable, str(HERE / script)])
    return status


if __name__ == "__main__":
    sys.exit(main())
