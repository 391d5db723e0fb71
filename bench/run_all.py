"""Run every benchmark in bench/ in one process group and print their tables (``make bench``).

Each benchmark prints its own table with pyyeti (or real time) as the baseline, measured in the same run.
Set OPENBLAS_CORETYPE/OPENBLAS_L2_SIZE as the machine has them (see docs/design.md).
"""
from __future__ import annotations

import os
import platform
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPTS = ["bench_integrate.py", "bench_srs.py", "bench_gmss.py", "bench_kernel.py", "bench_cla.py", "bench_memory.py",
           "bench_nodes.py"]


def main(argv: list[str]) -> int:
    names = argv or SCRIPTS
    print(f"# gmss_ros benchmarks, {time.strftime('%Y-%m-%d %H:%M')} on {platform.machine()} "
          f"({os.cpu_count()} cores), Python {platform.python_version()}")
    rc = 0
    for name in names:
        path = os.path.join(HERE, name)
        if not os.path.exists(path):
            print(f"\n## {name}: missing")
            rc = 1
            continue
        print(f"\n## {name}", flush=True)
        r = subprocess.run([sys.executable, path], cwd=os.path.dirname(HERE))
        rc = rc or r.returncode
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
