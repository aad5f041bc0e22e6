"""What a node costs before it steps once, and what a session saves (prints figures; all arms in one run).

    .venv/bin/python benchmarks/node_start.py             # 3 rounds of each arm
    .venv/bin/python benchmarks/node_start.py --rounds 5 --runs 12

Arms, each a recorded lockstep graph of one axis (plant, controller, reference, recorder, manager: 5 processes)
running a 1-sample step:
- *interpreters*: every node a new ``python -m ballscrew_ros`` interpreter (as ``ros2 run``, the launch file and
  bringup start them): imports, numba's cached kernels, rclpy, the DDS participant, discovery;
- *forked*: the nodes forked from a process that preloaded the package (the report's workers);
- *session*: ``--runs`` runs of one graph (:func:`ballscrew_ros.graph.run.run_session`); the figure per run is the
  cost of one more run (a reset between runs instead of new processes), from the difference to a 1-run session.
CPU is user + system of the node processes (``RUSAGE_CHILDREN`` of the process that waited for them).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

ARM = textwrap.dedent(
    """
    import json, resource, sys, time
    from pathlib import Path
    from ballscrew_ros.graph.axes import Axis
    from ballscrew_ros.graph.process import preload
    from ballscrew_ros.graph.run import run_graph, run_session
    from ballscrew_ros.loop.trajectory import Step
    arm, runs, out = sys.argv[1], int(sys.argv[2]), Path(sys.argv[3])
    if arm != "interpreters":
        preload()
    axes = [[Axis("x", "smc", Step(amplitude_mm=1.0), 0.001, out / f"bag{i}")] for i in range(runs)]
    t0 = time.monotonic()
    if arm == "session":
        run_session(axes, out / "logs", margin=0.0, fork=True)
    else:
        run_graph(axes[0], out / "logs", margin=0.0, fork=arm == "forked", domain_per_bag=True)
    wall = time.monotonic() - t0
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    print(json.dumps({"wall": wall, "cpu": r.ru_utime + r.ru_stime}))
    """
)
PROCESSES = 5  # plant, controller, reference, recorder, manager


def arm(name: str, runs: int) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        out = subprocess.run([sys.executable, "-c", ARM, name, str(runs), tmp], env=env, capture_output=True,
                             text=True, check=True, cwd=ROOT)  # fmt: skip
        return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--runs", type=int, default=10, help="runs of the session arm")
    args = parser.parse_args()
    got: dict[str, list[dict[str, float]]] = {"interpreters": [], "forked": [], "session1": [], "session": []}
    for _ in range(args.rounds):  # the arms interleaved
        got["interpreters"].append(arm("interpreters", 1))
        got["forked"].append(arm("forked", 1))
        got["session1"].append(arm("session", 1))
        got["session"].append(arm("session", args.runs))
    med = {k: {f: statistics.median(r[f] for r in v) for f in ("wall", "cpu")} for k, v in got.items()}
    print(f"load average before the last arm: {os.getloadavg()[0]:.2f}; {args.rounds} rounds, medians")
    print("| arm | wall per graph (s) | CPU per node process (s) |")
    print("|---|---|---|")
    for k in ("interpreters", "forked"):
        print(f"| {k}: a new graph | {med[k]['wall']:.2f} | {med[k]['cpu'] / PROCESSES:.3f} |")
    extra = {f: (med["session"][f] - med["session1"][f]) / (args.runs - 1) for f in ("wall", "cpu")}
    print(f"| session: one more run (of {args.runs}) | {extra['wall']:.3f} | {extra['cpu'] / PROCESSES:.4f} |")
    ratio = med["interpreters"]["wall"] / extra["wall"] if extra["wall"] > 0 else float("inf")
    print(f"a session's next run costs 1/{ratio:.0f} of a new graph of interpreters in wall time")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
