"""The spin loop of every node: a stop flag set by SIGINT/SIGTERM, the executor, ``main()`` of an executable.

``main()`` prints the node's parameter table on ``-h``/``--help`` (before rclpy starts), and refuses to start
(exit 2, one ``error:`` line) on an argument that is not rclpy's, bad ROS arguments, an unreadable or malformed
params file, a params-file node key that names no node of the package or nothing for this node, and a parameter the
node does not declare (:mod:`ballscrew_ros.nodes.parameters`).
"""

from __future__ import annotations

import math
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence

import rclpy
from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from rclpy.node import Node

from ballscrew_ros.nodes.parameters import Param, check_overrides, help_text, node_params
from ballscrew_ros.nodes.params_file import check_node_keys, params_files, read_params_file
from ballscrew_ros.wire.dds import use_profile


def make_executor(context: rclpy.context.Context | None = None) -> rclpy.executors.Executor:
    """rclpy's EventsExecutor where it exists (it holds 1 kHz across processes on 2 cores), else the default."""
    try:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    except ImportError:  # pragma: no cover - older rclpy
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)


class StopFlag:
    """Set by SIGINT/SIGTERM (or by the node itself); the spin loop polls it and returns.

    Lock-free, so a signal handler may set it: a handler runs between two bytecodes of the main thread, which
    may be inside ``threading.Event.set`` (holding its lock) from a callback or from a first handler that a
    second signal interrupts, and an Event there would deadlock the process for good (a supervised node that
    outlived its supervisor this way was seen blocked in nested handlers on one lock)."""

    def __init__(self) -> None:
        self._set = False
        self.signal: int | None = None

    def set(self, signum: int | None = None) -> None:
        if self.signal is None:
            self.signal = signum
        self._set = True

    def is_set(self) -> bool:
        return self._set

    def wait(self, timeout: float | None = None) -> bool:
        """Whether it is set, polled every 10 ms for at most ``timeout`` s (forever if None)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self._set and (deadline is None or time.monotonic() < deadline):
            time.sleep(0.01)
        return self._set


def spin_until_stopped(node: Node, stop: StopFlag, executor: rclpy.executors.Executor | None = None) -> None:
    """Spin ``node`` until ``stop`` is set or the context shuts down.

    EventsExecutor's ``spin()`` never returns after shutdown, so this spins until a future completes, which a
    20 Hz steady timer does once ``stop`` is set or the context is down; the timer also lets Python run the
    signal handlers. One ``spin_until_future_complete`` costs less CPU per event than a ``spin_once`` loop
    (measured ≈ 15-20 % per received message, ``benchmarks/loop.py``).
    """
    from rclpy.task import Future

    executor = executor or make_executor(node.context)
    executor.add_node(node)
    done = Future()

    def check() -> None:
        if (stop.is_set() or not node.context.ok()) and not done.done():
            done.set_result(None)

    timer = node.create_timer(0.05, check, clock=RclpyClock(clock_type=ClockType.STEADY_TIME))
    try:
        while not stop.is_set() and node.context.ok():
            executor.spin_until_future_complete(done, timeout_sec=1.0)
    finally:
        node.destroy_timer(timer)
        executor.remove_node(node)
        executor.shutdown(timeout_sec=1.0)


def run_node(
    factory: Callable[[StopFlag], Node],
    args: list[str] | None = None,
    spin: Callable[[Node, StopFlag], None] = spin_until_stopped,
) -> int:
    """main() of a node executable: init rclpy with ROS arguments, ``spin`` until Ctrl-C/SIGTERM, clean shutdown
    (the node's ``close()`` if it has one); exit code the node's ``exit_code``, 2 on bad start-up parameters.

    ``args`` are the command-line arguments after the program name (as ``python -m ballscrew_ros <cmd>`` passes
    them); with None, ``sys.argv`` is used as ``ros2 run`` passes it. A node with a ``PARAMS`` table in the module
    of ``factory`` (:func:`node_of`) takes no options of its own: ``-h``/``--help`` before any ``--ros-args``
    prints its parameters and returns 0 before rclpy starts, any other argument that is not rclpy's is refused
    (exit 2); a node without one (the recorder) parses its own options.
    """
    argv = list(sys.argv if args is None else ["ballscrew_ros", *args])
    exe, params = node_of(factory)
    head = argv[1 : argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if params is not None and ("-h" in head or "--help" in head):  # before rclpy: no context, no port bound
        print(help_text(f"ballscrew_ros {exe}", command_help(exe), params))
        return 0
    try:
        files = {path: read_params_file(path) for path in params_files(argv)}
        if params is not None:
            check_no_options(exe, argv)
        orphan, teardown = timeout(ORPHAN_TIMEOUT), timeout(TEARDOWN_TIMEOUT)
        use_profile(os.environ)  # before the process's first participant (a late joiner is matched at once)
        rclpy.init(args=argv, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except rclpy.impl.implementation_singleton.rclpy_implementation.RCLError as exc:  # bad --ros-args
        print(f"error: {rcl_message(exc)}", file=sys.stderr)
        return 2
    except rclpy.impl.implementation_singleton.rclpy_implementation.UnknownROSArgsError as exc:
        print(f"error: {unknown_ros_args(exc)}", file=sys.stderr)
        return 2
    stop = StopFlag()
    signals = (signal.SIGINT, signal.SIGTERM)
    parent = os.getppid()

    def on_signal(signum: int, _frame: object) -> None:
        stop.set(signum)

    if supervised():
        _watch_parent(parent, orphan)
    previous = {s: signal.signal(s, on_signal) for s in signals}
    node, code = None, 1
    try:
        node = factory(stop)
        check_overrides(node)  # nodes without declared Params too (the recorder)
        check_node_keys(files, node.get_fully_qualified_name(), node_names())
        spin(node, stop)
        code = int(getattr(node, "exit_code", 0))
        return code
    except (ValueError, rclpy.exceptions.ParameterException) as exc:  # bad start-up parameters: a clear message
        print(f"error: {exc}", file=sys.stderr)
        code = 2
        return code
    finally:
        watchdog = None
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()  # the node's own work ends here (final statuses, summary, a bag closed)
            watchdog = _exit_after(teardown, code, f"the middleware's teardown took over {teardown:g} s")
            node.destroy_node()
        for s, handler in previous.items():
            signal.signal(s, handler)
        if rclpy.ok():
            rclpy.shutdown()
        if watchdog is not None:
            watchdog.cancel()


ORPHAN_TIMEOUT = ("BALLSCREW_ORPHAN_TIMEOUT", 10.0)
"""s a node whose supervisor has died takes to stop before it exits regardless (a hang anywhere in its stop):
the environment variable, else the default."""

TEARDOWN_TIMEOUT = ("BALLSCREW_TEARDOWN_TIMEOUT", 5.0)
"""s the middleware's teardown (destroy_node, rclpy.shutdown) may take once a node has closed (the environment
variable, else the default); Fast DDS has been seen to hang there now and then, which made a supervisor kill a
node whose work was done."""


def timeout(setting: tuple[str, float]) -> float:
    """The seconds of a ``(variable, default)`` timeout setting: the environment's value if set (ValueError
    unless a number > 0), else the default."""
    name, default = setting
    text = os.environ.get(name)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a number of seconds > 0, got {text!r}")
    return value


PR_GET_PDEATHSIG = 2


def supervised() -> bool:
    """Whether a supervisor started this process to die with it (:func:`~ballscrew_ros.graph.process.
    die_with_parent` set ``PR_SET_PDEATHSIG``): a node started by hand (``ros2 run``, ``nohup``) is never
    ended for outliving its parent."""
    import ctypes

    sig = ctypes.c_int(0)
    return ctypes.CDLL(None).prctl(PR_GET_PDEATHSIG, ctypes.byref(sig)) == 0 and sig.value != 0


def _watch_parent(parent: int, orphan: float) -> threading.Thread:
    """A daemon thread that ends the process ``orphan`` s after its supervisor ``parent`` is gone (its parent
    changed), whatever the node's stop is doing. A thread, not the signal handler: a main thread stuck in C code
    never runs a Python signal handler, so the SIGTERM of PR_SET_PDEATHSIG alone may leave an orphan."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.25)
        time.sleep(orphan)
        print(f"warning: the supervisor is gone and the node did not stop within {orphan:g} s; exiting",
              file=sys.stderr, flush=True)  # fmt: skip
        os._exit(128 + signal.SIGTERM)

    thread = threading.Thread(target=watch, name="orphan watch", daemon=True)
    thread.start()
    return thread


def _exit_after(seconds: float, code: int, why: str) -> threading.Timer:
    """A started daemon timer that ends the process with ``code`` and one warning line (``why``) after ``seconds``
    unless cancelled."""

    def exit_now() -> None:
        print(f"warning: {why}; exiting", file=sys.stderr, flush=True)
        os._exit(code)

    timer = threading.Timer(seconds, exit_now)
    timer.daemon = True
    timer.start()
    return timer


def node_names() -> tuple[str, ...]:
    """The package's nodes: its ``nodes`` executables (``ballscrew_ros.__main__``), each named after itself."""
    from ballscrew_ros.__main__ import COMMANDS

    return tuple(name for name, (module, _) in COMMANDS.items() if module.startswith("ballscrew_ros.nodes."))


def node_of(factory: Callable[..., Node]) -> tuple[str, tuple[Param, ...] | None]:
    """The executable a node factory belongs to (its module's last name) and the parameters it declares
    (:func:`~ballscrew_ros.nodes.parameters.node_params` of that module; None: it has no table)."""
    module = sys.modules.get(getattr(factory, "__module__", "") or "")
    name = getattr(module, "__name__", "node").rsplit(".", 1)[-1]
    return name, None if module is None else node_params(module)


def command_help(exe: str) -> str:
    """The one-line help of executable ``exe`` (``ballscrew_ros.__main__``), or ''."""
    from ballscrew_ros.__main__ import COMMANDS

    return COMMANDS.get(exe, ("", ""))[1]


def check_no_options(exe: str, argv: Sequence[str]) -> None:
    """ValueError if ``argv`` (program name first) has an argument that is not rclpy's (``--ros-args ...``, the
    ``--`` that ends them): a node with a parameter table takes no options of its own."""
    from rclpy.utilities import remove_ros_args

    extra = [a for a in remove_ros_args(list(argv))[1:] if a != "--"]
    if extra:
        raise ValueError(f"unrecognized argument{'s' * (len(extra) > 1)}: {' '.join(extra)} ({exe} takes ROS "
                         f"arguments only, after --ros-args; --help lists its parameters)")  # fmt: skip


def unknown_ros_args(exc: Exception) -> str:
    """rclpy's UnknownROSArgsError (its text is the list of the arguments) as one line."""
    import ast

    try:
        args = [str(a) for a in ast.literal_eval(str(exc))]
    except (ValueError, SyntaxError):
        args = [str(exc)]
    return (f"unknown ROS argument{'s' * (len(args) > 1)} {' '.join(args)} after --ros-args (rclpy's are -p, -r, "
            "--params-file, --log-level, ...; options such as --help go before --ros-args)")  # fmt: skip


def rcl_message(exc: Exception) -> str:
    """rcl's error text on one line, without its source locations (``, at /src/parse.c:841``)."""
    text = re.sub(r",? at \S+:\d+", "", str(exc))
    return " ".join(text.split()).removeprefix("failed to initialize rcl: ")
