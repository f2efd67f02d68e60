"""What one grid_resolution costs to build: seconds and peak RSS of the grid tables.

    .venv/bin/python benchmarks/grid_build.py 256 512     # ~35 s on two shared cores

For each resolution, in a fresh process (so that peak RSS is that resolution's own): build
``parallel_env("convergence", contour_forces="grid", grid_resolution=R)``, reset it and take
one step; print the wall seconds and the process's peak RSS. ``contour_field.MAX_RESOLUTION``
and ``MAX_BUILD_WORK`` cite these numbers.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

_CHILD = """
import resource, time
import numpy as np
from swarm_env.formation_v1 import parallel_env
t = time.perf_counter()
env = parallel_env("convergence", contour_forces="grid", grid_resolution={res})
env.reset(seed=0)
env.step({{a: np.zeros(2, np.float32) for a in env.agents}})
print(f"{res:>6} {{time.perf_counter() - t:8.1f}} {{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:10.0f}}")
"""


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("resolutions", nargs="*", type=int, default=[256, 512])
    args = parser.parse_args(argv)
    print("resolution  seconds  peak RSS MiB")
    for res in args.resolutions:
        subprocess.run([sys.executable, "-c", _CHILD.format(res=res)], check=True)


if __name__ == "__main__":
    main()
