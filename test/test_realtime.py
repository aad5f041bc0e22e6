"""Real-time scheduling of the loop processes: every thread SCHED_FIFO at the requested priority, a refused
permission warned about once (the node runs on), the recorder's disk writer left at normal priority."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap

import pytest
from conftest import PYTHON, ROOT, Collector, NodeProcess, description_qos, ros_args, wait_until

from ballscrew_ros.loop import idle_poll, realtime, timing

# started at normal priority without CAP_SYS_NICE (and root's RLIMIT_RTPRIO is 0): what an unprivileged user has
NO_SYS_NICE = ["chrt", "--other", "0", "setpriv", "--bounding-set=-sys_nice", "--inh-caps=-sys_nice"]


def _run(code: str, prefix: list[str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*(prefix or []), PYTHON, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )


def test_policy_rejects_invalid_requests() -> None:
    with pytest.raises(ValueError, match="thread_priority must be 0"):
        realtime.Policy(priority=100)
    with pytest.raises(ValueError, match="cpu_affinity"):
        realtime.Policy(cpus=(os.cpu_count() + 7,))


def test_durations_percentiles_match_numpy_to_the_microsecond() -> None:
    import numpy as np

    rng = np.random.default_rng(7)
    ns = np.concatenate([rng.gamma(2.0, 60_000.0, 20_000), rng.uniform(20e6, 90e6, 40)]).astype(np.int64)
    d = timing.Durations()
    for v in ns:
        d.add(int(v))
    assert len(d) == len(ns)
    for q in (0, 50, 99, 99.9, 100):
        exact = np.percentile(ns, q, method="nearest") / 1e3
        assert abs(d.percentile_us(q) - exact) <= 1.0, q
    assert d.percentiles_us()["max"] == ns.max() / 1e3
    assert np.isnan(timing.Durations().percentiles_us()["p99"])


APPLY = """
    import json, os, threading, time
    from ballscrew_ros.loop import realtime
    base = len(os.listdir("/proc/self/task"))  # the main thread, and a BLAS worker where numpy starts one
    stop = threading.Event()
    before = [threading.Thread(target=stop.wait) for _ in range(3)]
    for t in before: t.start()
    applied = realtime.apply(realtime.Policy(priority=33))
    after = threading.Thread(target=stop.wait); after.start()   # created later: inherits the policy
    time.sleep(0.05)
    policies = realtime.thread_policies()
    stop.set()
    print(json.dumps({"applied": applied.as_dict(), "threads": applied.threads, "warning": applied.warning,
                      "policies": sorted(set(map(tuple, policies.values()))), "n": len(policies), "base": base}))
"""


def test_apply_sets_every_thread_and_new_threads_inherit() -> None:
    out = json.loads(_run(APPLY).stdout)
    assert out["applied"]["scheduling"] == "SCHED_FIFO" and out["applied"]["priority"] == 33
    assert out["threads"] == out["base"] + 3 and out["n"] == out["base"] + 4  # 3 before; the later inherited
    assert out["policies"] == [["SCHED_FIFO", 33]]
    assert out["warning"] == ""


def test_apply_without_permission_warns_and_stays_normal() -> None:
    out = json.loads(_run(APPLY, prefix=NO_SYS_NICE).stdout)
    assert out["applied"]["scheduling"] == "SCHED_OTHER"
    assert out["policies"] == [["SCHED_OTHER", 0]]
    assert "refused" in out["warning"] and "limits.conf" in out["warning"] and "sys_nice" in out["warning"]


def _policies_when_up(proc: NodeProcess, pattern: str, timeout: float = 60.0) -> dict[int, tuple[str, int]]:
    """The node's thread policies once its log matches ``pattern``; Fast DDS's asynchronous writer thread
    (``realtime.NORMAL_THREADS``) must be at normal priority, and is left out of the result."""
    assert wait_until(lambda: re.search(pattern, proc.log()) or proc.poll() is not None, timeout), proc.log()
    assert proc.poll() is None, proc.log()
    policies = realtime.thread_policies(proc.pid)
    normal = {t for t in policies if realtime.thread_name(t, proc.pid).startswith(realtime.NORMAL_THREADS)}
    assert normal, "no Fast DDS asynchronous writer thread found"
    assert {policies.pop(t) for t in normal} == {("SCHED_OTHER", 0)}
    return policies


@pytest.mark.ros
@pytest.mark.parametrize(
    ("executable", "params"),
    [
        ("plant", {"mode": "lockstep", "wait_for_subscribers": 5}),
        ("controller", {}),
        ("reference", {}),
        ("relay", {}),
    ],
)
def test_every_thread_of_a_loop_node_runs_sched_fifo(start_node, ros_node, executable, params) -> None:
    from std_msgs.msg import String

    descriptions: list[str] = []
    keep = descriptions.append
    ros_node.create_subscription(String, "run_description", lambda m: keep(m.data), description_qos())
    proc = start_node(executable, *ros_args(thread_priority=37, **params))
    policies = _policies_when_up(proc, f"{executable}: SCHED_FIFO priority 37 on \\d+ threads")
    assert len(policies) > 5  # the Python thread and the DDS threads
    assert set(policies.values()) == {("SCHED_FIFO", 37)}, policies
    assert proc.log().count("refused") == 0
    if executable != "relay":  # the relay describes no run
        assert wait_until(lambda: any(f'"node": "{executable}"' in d for d in descriptions), 20)
        desc = next(json.loads(d) for d in descriptions if f'"node": "{executable}"' in d)
        assert desc["realtime"]["scheduling"] == "SCHED_FIFO" and desc["realtime"]["priority"] == 37


LEAD = """
    import json, os, threading
    from ballscrew_ros.loop import realtime
    realtime.apply(realtime.Policy(priority=30))
    out = {}
    def clock():
        out["lead"] = realtime.lead_thread()
        out["tid"] = threading.get_native_id()
    t = threading.Thread(target=clock)
    t.start(); t.join()
    out["main"] = os.sched_getparam(0).sched_priority
    realtime.normal_scheduling()
    out["normal"] = realtime.lead_thread()
    print(json.dumps(out))
"""


def test_the_sample_clock_thread_runs_one_priority_above_its_process() -> None:
    out = json.loads(_run(LEAD).stdout)
    assert out == {"lead": 30 + realtime.LEAD, "tid": out["tid"], "main": 30, "normal": 0}


@pytest.mark.ros
def test_a_realtime_plant_ticks_above_its_other_threads(start_node) -> None:
    proc = start_node("plant", *ros_args(thread_priority=37, mode="realtime", wait_for_subscribers=0,
                                         wait_for_answer=False))  # fmt: skip
    policies = _policies_when_up(proc, "plant: starting")
    lead = ("SCHED_FIFO", 37 + realtime.LEAD)
    assert wait_until(lambda: lead in realtime.thread_policies(proc.pid).values(), 10), policies
    policies = _policies_when_up(proc, "plant: starting")
    assert sorted(policies.values()).count(lead) == 1, policies  # the tick thread, and only it
    assert {p for p in policies.values() if p != lead} == {("SCHED_FIFO", 37)}, policies


@pytest.mark.ros
def test_a_node_takes_the_default_priority_from_its_own_environment(start_node) -> None:
    """``$BALLSCREW_THREAD_PRIORITY`` as the node's process has it: the suite forks its nodes from a warm process
    that imported the node modules with the variable at 0, and a default read at import kept that 0."""
    assert os.environ[realtime.PRIORITY_ENV] == "0"  # the suite's (conftest), so the forking process's too
    proc = start_node("controller", env={realtime.PRIORITY_ENV: "33"})
    policies = _policies_when_up(proc, "controller: SCHED_FIFO priority 33 on \\d+ threads")
    assert set(policies.values()) == {("SCHED_FIFO", 33)}, policies


@pytest.mark.ros
def test_thread_priority_zero_keeps_normal_scheduling(start_node) -> None:
    proc = start_node("controller", *ros_args(thread_priority=0))
    policies = _policies_when_up(proc, "controller: SCHED_OTHER priority 0")
    assert set(policies.values()) == {("SCHED_OTHER", 0)}


@pytest.mark.ros
def test_a_node_refused_the_priority_warns_once_and_runs(ros_domain, tmp_path, ros_node) -> None:
    from diagnostic_msgs.msg import DiagnosticArray

    argv = [
        *NO_SYS_NICE,
        PYTHON,
        "-m",
        "ballscrew_ros",
        "plant",
        *ros_args(mode="lockstep", wait_for_subscribers=5),
    ]
    env = {k: v for k, v in os.environ.items() if k != realtime.PRIORITY_ENV}  # the default: 50
    proc = NodeProcess(argv, tmp_path / "plant.log", env=env)
    diags = Collector(ros_node, DiagnosticArray, "/diagnostics", depth=10)
    try:
        policies = _policies_when_up(proc, "plant: SCHED_OTHER priority 0")
        assert set(policies.values()) == {("SCHED_OTHER", 0)}
        assert proc.log().count("SCHED_FIFO priority 50 refused") == 1, proc.log()
        assert "limits.conf" in proc.log() and "--cap-add=sys_nice" in proc.log()
        assert diags.wait_for(1, 20), "no diagnostics: the node did not keep running"
        values = {kv.key: kv.value for kv in diags.messages[-1].status[0].values}
        assert values["scheduling"] == repr("SCHED_OTHER")
        assert proc.poll() is None
    finally:
        assert proc.stop() == 0, proc.log()


@pytest.mark.ros
def test_recorder_receives_sched_fifo_and_writes_at_normal_priority(start_node, tmp_path) -> None:
    proc = start_node("recorder", "-o", str(tmp_path / "bag"), "--thread-priority", "41")
    policies = _policies_when_up(proc, r"disk writer thread \d+ at normal priority")
    writer = int(re.search(r"disk writer thread (\d+)", proc.log()).group(1))
    assert policies.pop(writer) == ("SCHED_OTHER", 0)
    assert set(policies.values()) == {("SCHED_FIFO", 41)}, policies
    assert proc.stop() == 0


def test_recorder_rejects_an_invalid_priority(tmp_path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "ballscrew_ros", "recorder", "-o", str(tmp_path / "b"), "--thread-priority", "120"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )
    assert out.returncode == 2 and "thread_priority must be 0" in out.stderr


def _pollers_of(parent: int) -> list[int]:
    """Live SCHED_IDLE busy loops (:func:`~ballscrew_ros.loop.idle_poll.busy_loops`) whose parent is ``parent``."""
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                state, ppid = f.read().rsplit(")", 1)[1].split()[:2]
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                cmdline = f.read()
        except OSError:
            continue
        if int(ppid) == parent and state != "Z" and b"SCHED_IDLE" in cmdline:
            out.append(int(entry))
    return out


def test_idle_pollers_run_below_everything_and_die_with_their_parent() -> None:
    with idle_poll.busy_loops(2) as procs:
        assert wait_until(lambda: all(os.sched_getscheduler(p.pid) == os.SCHED_IDLE for p in procs), 10)
    assert all(p.poll() is not None for p in procs)
    # a parent killed outright takes its pollers with it (PR_SET_PDEATHSIG)
    code = "import time\nfrom ballscrew_ros.loop import idle_poll\n"
    code += "with idle_poll.busy_loops(1):\n    time.sleep(60)"
    parent = subprocess.Popen([PYTHON, "-c", code], cwd=ROOT)
    assert wait_until(lambda: len(_pollers_of(parent.pid)) == 1, 10)
    (poller,) = _pollers_of(parent.pid)
    assert wait_until(lambda: os.sched_getscheduler(poller) == os.SCHED_IDLE, 10)  # past its PR_SET_PDEATHSIG
    parent.kill()
    parent.wait(10)

    def gone() -> bool:
        try:
            with open(f"/proc/{poller}/stat") as f:
                return f.read().rsplit(")", 1)[1].split()[0] == "Z"
        except FileNotFoundError:
            return True

    assert wait_until(gone, 5)


def test_bringup_idle_poll_keeps_one_poller_per_cpu_for_the_run(start_node) -> None:
    bringup = start_node("bringup", "--controller", "smc", "--reference", "sine", "--duration", "2", "--idle-poll")
    assert wait_until(lambda: len(_pollers_of(bringup.proc.pid)) == os.cpu_count(), 30), bringup.log()
    assert bringup.wait(120) == 0, bringup.log()
    assert "samples" in bringup.log()
    assert _pollers_of(bringup.proc.pid) == []
