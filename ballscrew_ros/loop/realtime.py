"""Real-time scheduling of a loop process, as ros2_control's controller_manager does it.

No ROS import: the nodes call :func:`apply` once their start-up work is done (integrator compiled, laws warmed
up, DDS participant created) and before they spin. Every thread the process has then (the Python main thread
and the DDS threads) gets ``SCHED_FIFO`` at ``priority``; threads created later inherit the policy from their
creator. ``priority`` 0 keeps the normal policy (``SCHED_OTHER``). Where the kernel refuses (no CAP_SYS_NICE,
RLIMIT_RTPRIO below the priority) the process keeps running at normal priority and :attr:`Applied.warning` says
how to grant it. A SCHED_FIFO thread must never spin: the loops here only sleep or wait.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

GRANT_HINT = (
    "to grant it, add the user to a group 'realtime' with '@realtime - rtprio 98' and '@realtime - memlock "
    "unlimited' in /etc/security/limits.conf (then log in again), or give the process CAP_SYS_NICE; in docker: "
    "--cap-add=sys_nice --ulimit rtprio=99 --ulimit memlock=-1"
)

_MCL_CURRENT, _MCL_FUTURE = 1, 2

PRIORITY_ENV = "BALLSCREW_THREAD_PRIORITY"
DEFAULT_PRIORITY = 50  # ros2_control's controller_manager


def default_priority() -> int:
    """The loop nodes' default ``thread_priority``: 50 (ros2_control's), or ``$BALLSCREW_THREAD_PRIORITY``. A
    supervisor that runs lockstep graphs (report, bringup --mode lockstep, the test suite) sets it to 0: a lockstep
    graph is a flat-out ping-pong, and there rclpy's EventsExecutor was seen busy-looping inside
    ``spin_until_future_complete`` (C++, GIL held) — harmless at normal priority, while under SCHED_FIFO two such
    threads took both cores of this 2-core machine for minutes."""
    value = os.environ.get(PRIORITY_ENV, str(DEFAULT_PRIORITY))
    try:
        return int(value)
    except ValueError:
        raise ValueError(f"{PRIORITY_ENV} must be an integer 0-99, got {value!r}") from None


NORMAL_THREADS = ("dds.asyn",)
"""Name prefixes of threads kept at normal priority: Fast DDS's asynchronous writer thread (resends and
late-joiner data; publishing itself is synchronous in Jazzy) can busy-loop on a writer mutex it fails to take
(ros2/rmw_fastrtps#666, eProsima/Fast-DDS#5272: 92 % CPU in ``dds.asyn.0.0`` of a SCHED_FIFO process that then
stopped). Seen here too: under SCHED_FIFO two such threads took both cores and the graph stalled; at normal
priority a spin only costs CPU time the SCHED_FIFO threads preempt."""


@dataclass(frozen=True)
class Policy:
    """What a loop process asks for: SCHED_FIFO ``priority`` (1-99; 0 = normal), ``cpus`` (empty = any),
    ``lock_memory`` (mlockall of current and future pages)."""

    priority: int = DEFAULT_PRIORITY
    cpus: tuple[int, ...] = ()
    lock_memory: bool = False

    def parameters(self) -> dict[str, Any]:
        """The nodes' ROS parameters for this policy (``thread_priority``, ``lock_memory``, ``cpu_affinity``)."""
        out: dict[str, Any] = {"thread_priority": self.priority, "lock_memory": self.lock_memory}
        if self.cpus:
            out["cpu_affinity"] = "[" + ",".join(map(str, self.cpus)) + "]"
        return out

    def __post_init__(self) -> None:
        if not 0 <= self.priority <= 99:
            raise ValueError(f"thread_priority must be 0 (normal) or 1-99 (SCHED_FIFO), got {self.priority}")
        allowed = os.sched_getaffinity(0)
        bad = sorted(set(self.cpus) - allowed)
        if bad:
            raise ValueError(f"cpu_affinity {list(self.cpus)}: CPUs {bad} not allowed {sorted(allowed)}")

    @staticmethod
    def add_arguments(parser: Any, what: str) -> None:
        """``--thread-priority`` / ``--cpu-affinity`` / ``--lock-memory`` on an argparse parser (the command-line
        form of the nodes' real-time parameters); ``what`` says whose threads the priority is for."""
        parser.add_argument(
            "--thread-priority",
            type=int,
            default=None,
            help=f"SCHED_FIFO priority of {what} (1-99; 0 = normal)",
        )
        parser.add_argument(
            "--cpu-affinity", type=int, nargs="+", default=[], metavar="CPU", help="CPUs to run on"
        )
        parser.add_argument("--lock-memory", action="store_true", help="lock the process's memory (mlockall)")

    @classmethod
    def from_arguments(cls, parser: Any, args: Any, priority: int) -> Policy:
        """The policy of :meth:`add_arguments`' options (``priority`` if none was given); a bad value is the
        parser's one-line error. ``args.thread_priority`` is set to the priority used."""
        if args.thread_priority is None:
            args.thread_priority = priority
        try:
            return cls(args.thread_priority, tuple(args.cpu_affinity), args.lock_memory)
        except ValueError as exc:
            parser.error(str(exc))
            raise  # parser.error exits


@dataclass
class Applied:
    """What the process got: ``scheduling`` SCHED_FIFO / SCHED_OTHER, its ``priority``, ``cpus``, whether memory is
    locked, how many threads were set, and the reason (with how to grant it) when a request was refused."""

    scheduling: str = "SCHED_OTHER"
    priority: int = 0
    cpus: list[int] = field(default_factory=list)
    memory_locked: bool = False
    threads: int = 0
    warning: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in ("scheduling", "priority", "cpus", "memory_locked")}


def thread_ids() -> list[int]:
    """Kernel thread ids of this process (``/proc/self/task``)."""
    return sorted(int(t) for t in os.listdir("/proc/self/task"))


def thread_name(tid: int, pid: int | str = "self") -> str:
    """The kernel name of a thread (``comm``), "" if it has ended."""
    try:
        with open(f"/proc/{pid}/task/{tid}/comm") as f:
            return f.read().strip()
    except OSError:
        return ""


def _set_all(setter: Any, exclude: Iterable[int]) -> int:
    """Call ``setter(tid)`` on every thread until no new thread appears (one may start meanwhile)."""
    done: set[int] = set(exclude)
    while True:
        todo = [t for t in thread_ids() if t not in done]
        if not todo:
            return len(done) - len(set(exclude))
        for tid in todo:
            with contextlib.suppress(ProcessLookupError):  # the thread ended meanwhile
                setter(tid)
            done.add(tid)


def apply(policy: Policy, exclude: Sequence[int] = ()) -> Applied:
    """Give every thread of the process (but the kernel thread ids in ``exclude``) the requested policy.

    Threads named like :data:`NORMAL_THREADS` are put on the normal policy. Never raises for a refused
    permission: the process keeps the normal policy and ``warning`` says why.
    """
    out = Applied(cpus=sorted(os.sched_getaffinity(0)))
    normal_tids = [t for t in thread_ids() if thread_name(t).startswith(NORMAL_THREADS)]
    for tid in normal_tids:
        with contextlib.suppress(ProcessLookupError):
            os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
    fifo_exclude = [*exclude, *normal_tids]
    problems: list[str] = []
    if policy.cpus:
        cpus = set(policy.cpus)
        _set_all(lambda tid: os.sched_setaffinity(tid, cpus), exclude)
        out.cpus = sorted(cpus)
    normal = os.sched_param(0)
    if policy.priority > 0:
        param = os.sched_param(policy.priority)
        try:
            out.threads = _set_all(lambda tid: os.sched_setscheduler(tid, os.SCHED_FIFO, param), fifo_exclude)
            out.scheduling, out.priority = "SCHED_FIFO", policy.priority
        except PermissionError:
            soft, _ = _rtprio_limit()
            problems.append(
                f"SCHED_FIFO priority {policy.priority} refused (no CAP_SYS_NICE, RLIMIT_RTPRIO {soft}): running "
                "at normal priority"
            )
    if out.scheduling == "SCHED_OTHER":  # asked for, or the fallback (also under an inherited `chrt -f`)
        out.threads = _set_all(lambda tid: os.sched_setscheduler(tid, os.SCHED_OTHER, normal), fifo_exclude)
    if policy.lock_memory:
        libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
        if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) == 0:
            out.memory_locked = True
        else:
            problems.append(f"mlockall refused ({os.strerror(ctypes.get_errno())}): memory stays pageable")
    if problems:
        out.warning = "; ".join(problems) + "; " + GRANT_HINT
    return out


LEAD = 1
"""Priority levels :func:`lead_thread` puts a sample clock above its process's other threads."""


def normal_scheduling(tid: int | None = 0) -> None:
    """Put thread ``tid`` (0: the calling one; None: nothing) back on SCHED_OTHER, e.g. a disk writer started by
    a SCHED_FIFO receiver (a new thread inherits its creator's policy)."""
    if tid is not None:
        os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))


def lead_thread() -> int:
    """Raise the calling thread one SCHED_FIFO priority above the rest of its process (:data:`LEAD`), for the
    thread that keeps a sample clock (the plant's tick): it then preempts its own process's executor and DDS
    threads instead of waking behind them. ros2_control's controller_manager likewise keeps its update thread
    apart from the executor's. Returns the priority it runs at; 0 when it is not SCHED_FIFO, and its priority
    unchanged at 99 or where the kernel refuses (RLIMIT_RTPRIO at the process's own priority)."""
    if os.sched_getscheduler(0) != os.SCHED_FIFO:
        return 0
    own = os.sched_getparam(0).sched_priority
    with contextlib.suppress(PermissionError, OSError):
        os.sched_setparam(0, os.sched_param(min(own + LEAD, 99)))
    return os.sched_getparam(0).sched_priority


def _rtprio_limit() -> tuple[int, int]:
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_RTPRIO)
    return int(soft), int(hard)


def thread_policies(pid: int | None = None) -> dict[int, tuple[str, int]]:
    """(policy name, priority) of every thread of ``pid`` (default: this process), by kernel thread id."""
    names = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR"}
    names.update({getattr(os, n): n for n in ("SCHED_BATCH", "SCHED_IDLE") if hasattr(os, n)})
    out = {}
    for t in os.listdir(f"/proc/{pid or 'self'}/task"):
        with contextlib.suppress(ProcessLookupError):
            tid = int(t)
            out[tid] = (names.get(os.sched_getscheduler(tid), "?"), os.sched_getparam(tid).sched_priority)
    return out
