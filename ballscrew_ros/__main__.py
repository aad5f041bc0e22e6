"""``python -m ballscrew_ros <command> [args]``: every executable and tool of the package from a plain venv.

ROS executables take the same arguments as under ``ros2 run ballscrew_ros <command>`` (including
``--ros-args``). Each command is a module with a ``main(argv: list[str] | None = None) -> int``, imported only
when it is run, so ``python -m ballscrew_ros demo`` never loads rclpy.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys

# One row a command: name, package (cli | nodes: ballscrew_ros.<package>.<name>), one-line help. Add a command
# here only: setup.py makes every nodes row, and bringup, a ROS executable (console_scripts in lib/ballscrew_ros).
_TABLE = """
simulate   cli   one offline closed-loop run (smc/csmc/fsmc, step/sine), figures
compare    cli   the chapter's 3 controllers x 4 scenarios table and §6 verdicts
demo       cli   open-loop plant demo: stick, presliding, break-away, Stribeck curve
plant      nodes ROS node: the simulated axis on joint_states (realtime or lockstep)
controller nodes ROS node: SMC / CSMC / FSMC on joint_states + reference
reference  nodes ROS node: step / sine / trapezoid setpoints on reference
torque_source nodes ROS node: open-loop torque (ramp to break-away, presliding sines) on torque_command
live       nodes ROS node: the graph on a Foxglove WebSocket (ws://127.0.0.1:8765), derived µm/mm channels
bringup    cli   start plant, controller, reference as processes; print a summary
recorder   nodes ROS node: record every topic of the graph to a rosbag2 MCAP bag
relay      nodes ROS node: seeded delay/jitter/loss between plant and controller
manager    nodes ROS node: configures, then activates, a graph's lifecycle nodes
sweep      cli   delay x loss x controller (x friction mismatch) grid, tabulated
tune       cli   best gains of a law by constrained Bayesian optimisation (optuna) of the offline loop
bag        cli   bag recover DIR (rebuild a killed recording), bag info DIR
play       cli   republish a bag with its original timing (--rate, --topics, --loop)
analyze    cli   metrics of recorded bags, one row per bag (--json, --csv)
plot       cli   error (um) and control input (N·m) per controller, Figs 11-14 layout
report     cli   reproduction report: §6 claims, Figs 11-14, metrics, §7 DBB
dbb        cli   ISO 230-4 circular test (DBB) of two-axis bags/npz or --simulate
experiment cli   identification experiments on the ROS graph, recorded: experiment friction --out DIR
replay     cli   a bag against an axis model: open-loop torque replay or closed-loop rerun, residuals
identify   cli   J and LuGre friction from experiment friction bags: estimates, stderr, 95 % intervals
"""
COMMANDS: dict[str, tuple[str, str]] = {
    name: (f"ballscrew_ros.{package}.{name}", help_.strip())
    for name, package, help_ in (line.split(maxsplit=2) for line in _TABLE.strip().splitlines())
}
"""name -> (module, one-line help)."""


def _usage() -> str:
    width = max(map(len, COMMANDS))
    lines = ["usage: python -m ballscrew_ros <command> [args]", "", "commands:"]
    lines += [f"  {name:<{width}}  {help_}" for name, (_, help_) in COMMANDS.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(_usage())
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"unknown command {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    try:
        module = importlib.import_module(COMMANDS[name][0])
        sys.argv = [f"ballscrew_ros {name}", *rest]
        result = module.main(rest)
        sys.stdout.flush()
    except KeyboardInterrupt:  # Ctrl-C before the command took over its signals (while importing): no traceback
        return 128 + signal.SIGINT
    except BrokenPipeError:  # the reader went away (``bag info DIR | head -1``): stop quietly, as shell tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # nothing left to flush at exit
        return 128 + signal.SIGPIPE
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
