"""``bag_player`` node: republishes a bag's serialized messages at their recorded log times (``play``'s node).

Each message's bytes are published unchanged, scaled in time by ``rate``, on a publisher with the QoS the bag
says was offered (so the latched ``run_description`` is transient-local again); ``namespace`` moves the axis
topics. ``live``: a ``live`` node process (:mod:`ballscrew_ros.nodes.live`) serves the played axes; playing
waits (up to ``wait_for_subscribers`` s, at least :data:`LIVE_WAIT_S`) until it subscribes, and after the bag the
view stays up until Ctrl-C. A wait of a second or more is said on stderr (for what, how long), and so are
topics still without a subscriber when it ends. The argparse shell is :mod:`ballscrew_ros.cli.play`.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import subprocess
import sys
import time
from typing import Any

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.load import bag_dir
from ballscrew_ros.wire import live_channels
from ballscrew_ros.wire.topics import relative, resolve


def _message_class(msgtype: str) -> Any:
    pkg, kind, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError):
        raise BagError(f"message type {msgtype!r} of the bag is not importable here") from None


def _qos(offered: list[Any]) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    if offered:
        first = offered[0]
        if first.reliability.name == "BEST_EFFORT":
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
        if first.durability.name == "TRANSIENT_LOCAL":
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
            qos.depth = max(1, first.depth)
    return qos


LIVE_WAIT_S = 30.0
"""With ``live``: the longest wait for the live node to subscribe before playing (its start-up, discovery)."""


def _start_live(args: argparse.Namespace, topics: list[str]) -> tuple[subprocess.Popen, set[str]]:
    """The ``live`` node serving the axes of the played ``topics`` (their namespaces), on this stderr; and the
    topics it subscribes to."""
    axes = sorted({t.rsplit("/", 1)[0] or "/" for t in topics if relative(t) == "joint_states"}) or ["/"]
    params = {"axes": ",".join(axes), "host": args.live_host, "port": args.live_port}
    ros = [a for name, value in params.items() for a in ("-p", f"{name}:={value}")]
    proc = subprocess.Popen([sys.executable, "-m", "ballscrew_ros", "live", "--ros-args", *ros])
    return proc, set(live_channels.channels(axes))


def _stop(proc: subprocess.Popen | None) -> None:
    if proc is not None and proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def _selected(topic: str, wanted: list[str] | None) -> bool:
    return wanted is None or topic in wanted or relative(topic) in wanted


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def waiting_line(wait: float, topics: list[str], folder: object) -> str:
    """What the subscribers' wait waits for, said once before it: every topic needs one subscriber."""
    each = topics[0] if len(topics) == 1 else f"each of {len(topics)} topics ({', '.join(sorted(topics))})"
    return f"waiting up to {wait:g} s for 1 subscriber on {each} before playing {folder}"


def play(args: argparse.Namespace) -> int:
    """Play the bag as ``args`` say (bag, rate, topics, loop, namespace, wait_for_subscribers, delay); 0 when
    done or stopped (SIGINT, SIGTERM: every wait is cut short, the publishers stop cleanly), BagError if the bag
    cannot be played."""
    from ballscrew_ros.nodes.spin import StopFlag

    stop = StopFlag()  # set by SIGINT / SIGTERM (rclpy's own handlers would shut its context under a publish)
    previous = {sig: signal.signal(sig, lambda signum, _frame: stop.set(signum)) for sig in STOP_SIGNALS}
    try:
        return _play(args, stop)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _play(args: argparse.Namespace, stop: Any) -> int:
    import rclpy
    from rclpy.node import Node
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.rosbag2 import ReaderError

    from ballscrew_ros.wire.dds import use_profile

    folder = bag_dir(args.bag)
    use_profile(os.environ)  # before the process's first participant
    if stop.is_set():
        print(f"stopped by signal {stop.signal} before playing {folder}", file=sys.stderr, flush=True)
        return 0
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = Node("bag_player")
    live = None

    def sleep(seconds: float) -> bool:
        """Sleep, or less if stopped meanwhile (a long wait is polled; a short one, between two messages, is
        exact); whether to go on."""
        if seconds > 0.05:
            return not stop.wait(seconds)
        if seconds > 0:
            time.sleep(seconds)
        return not stop.is_set()

    try:
        try:
            reader = AnyReader([folder])
            reader.open()
        except (AnyReaderError, ReaderError, OSError) as exc:
            raise BagError(f"{folder}: cannot read bag ({exc})") from None
        conns = [c for c in reader.connections if _selected(c.topic, args.topics)]
        if not conns:
            have = sorted({c.topic for c in reader.connections})
            raise BagError(f"{folder}: none of the topics {args.topics} in the bag (it has {have})")
        pubs = {}
        for c in conns:
            name = c.topic if args.namespace is None else resolve(relative(c.topic), args.namespace)
            offered = getattr(c.ext, "offered_qos_profiles", [])
            pubs[c.id] = node.create_publisher(_message_class(c.msgtype), name, _qos(offered))
        wait, waited = args.wait_for_subscribers, list(pubs.values())
        if getattr(args, "live", False):
            live, served = _start_live(args, [p.topic_name for p in waited])
            wait, waited = max(wait, LIVE_WAIT_S), [p for p in waited if p.topic_name in served]
        deadline = time.monotonic() + wait
        if wait >= 1.0 and any(p.get_subscription_count() == 0 for p in waited):
            print(waiting_line(wait, [p.topic_name for p in waited], folder), file=sys.stderr, flush=True)
        while time.monotonic() < deadline and any(p.get_subscription_count() == 0 for p in waited):
            if live is not None and live.poll() is not None:
                return live.returncode  # it could not serve (it said why)
            if not sleep(0.01):
                break
        alone = sorted(p.topic_name for p in waited if p.get_subscription_count() == 0)
        if wait > 0 and alone and not stop.is_set():
            which = "any of them" if len(alone) == len(waited) > 1 else ", ".join(alone)
            print(f"no subscriber on {which} after {wait:g} s; playing anyway", file=sys.stderr, flush=True)
        if args.delay >= 1.0:
            print(f"waiting {args.delay:g} s before playing {folder}", file=sys.stderr, flush=True)
        if stop.is_set() or not sleep(args.delay):  # e.g. let a just-matched reliable reader finish its handshake
            print(f"stopped by signal {stop.signal} before playing {folder}", file=sys.stderr, flush=True)
            return 0
        total = 0
        while not stop.is_set():
            start_wall = 0.0
            start_log: int | None = None
            for conn, log_time, raw in reader.messages(connections=conns):
                if start_log is None:  # the clock starts at the first message (the reader loads a chunk first)
                    start_log, start_wall = log_time, time.monotonic()
                due = start_wall + (log_time - start_log) * 1e-9 / args.rate
                if not sleep(due - time.monotonic()):
                    break
                pubs[conn.id].publish(bytes(raw))
                total += 1
            if not args.loop:
                break
        reader.close()
        time.sleep(0.2)  # let reliable writers deliver the tail before the node goes away
        stopped = f" (stopped by signal {stop.signal})" if stop.is_set() else ""
        print(f"played {total} messages from {folder}{stopped}", file=sys.stderr, flush=True)
        while live is not None and live.poll() is None and sleep(0.1):  # the view stays up until stopped
            pass
        return 0 if live is None or stop.is_set() else live.returncode
    finally:
        _stop(live)
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
