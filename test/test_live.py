"""The live view: a real WebSocket client (``websockets``) on the ``live`` node of a running graph and of ``play
--live`` receives the recorded bag's values; clients that connect mid-run or drop abruptly leave the loop's counts
unchanged; the shipped layouts name only channels the node serves."""

from __future__ import annotations

import asyncio
import json
import re
import socket
import struct
import threading
import time
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import websockets
from conftest import ROOT, wait_until
from rosbags.typesys import Stores, get_typestore

from ballscrew_ros.bag import load
from ballscrew_ros.graph.axes import Axis, recorded_graph
from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import Sine
from ballscrew_ros.physics.params import MECHANICS
from ballscrew_ros.wire import live_channels as lc
from ballscrew_ros.wire.cdr import stamp_ns

LAYOUTS = ROOT / "layouts"
SINE = Sine(amplitude_mm=1.0, frequency_hz=1.0)
TYPES = get_typestore(Stores.ROS2_JAZZY)


class Client:
    """A Foxglove WebSocket client in a thread of its own: the advertised channels by topic and, per subscribed
    topic, every message received as ``(log_time_ns, payload)``."""

    def __init__(self, url: str, topics: list[str]) -> None:
        self.url, self.topics = url, topics
        self.channels: dict[str, dict[str, Any]] = {}
        self.messages: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
        self.closed = False
        self._loop = asyncio.new_event_loop()
        self._stop: asyncio.Event | None = None
        self._ws: Any = None
        self._thread = threading.Thread(target=self._loop.run_until_complete, args=(self._main(),), daemon=True)
        self._thread.start()

    async def _main(self) -> None:
        self._stop = asyncio.Event()
        async with websockets.connect(self.url, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
            self._ws, subs = ws, {}
            recv = asyncio.ensure_future(ws.recv())
            stop = asyncio.ensure_future(self._stop.wait())
            while True:
                done, _ = await asyncio.wait({recv, stop}, return_when=asyncio.FIRST_COMPLETED)
                if stop in done:
                    recv.cancel()
                    return
                try:
                    frame = recv.result()
                except websockets.ConnectionClosed:
                    self.closed = True
                    stop.cancel()
                    return
                recv = asyncio.ensure_future(ws.recv())
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg["op"] == "advertise":
                        self.channels.update({c["topic"]: c for c in msg["channels"]})
                        wanted = [c for t, c in self.channels.items() if t in self.topics]
                        subs = {i: c["topic"] for i, c in enumerate(wanted, 1)}
                        subscribe = [{"id": i, "channelId": c["id"]} for i, c in enumerate(wanted, 1)]
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subscribe}))
                elif frame[0] == 1:  # message data: opcode, subscription id u32, log time u64, payload
                    sub, log_time = struct.unpack_from("<IQ", frame, 1)
                    self.messages[subs[sub]].append((log_time, frame[13:]))

    def close(self) -> None:
        self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(10)

    def abort(self) -> None:
        """Drop the connection as a killed viewer does: a TCP reset, no WebSocket close."""
        sock = self._ws.transport.get_extra_info("socket")
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        self._loop.call_soon_threadsafe(self._ws.transport.abort)
        self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(10)


def served_url(proc: Any, timeout: float = 60.0) -> str:
    """The ``ws://`` URL a live node printed."""
    pattern = re.compile(r"serving .* on (ws://\S+)")
    assert wait_until(lambda: pattern.search(proc.log()) is not None, timeout), proc.log()
    return pattern.findall(proc.log())[-1]


def states(client: Client, topic: str) -> dict[int, float]:
    """stamp → position[0] of the ``JointState`` messages received on ``topic`` (decoded by rosbags)."""
    out = {}
    for log_time, raw in client.messages[topic]:
        msg = TYPES.deserialize_cdr(raw, "sensor_msgs/msg/JointState")
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        assert log_time == stamp  # log time = the sample's stamp (sim time), as in a bag
        out[stamp] = float(msg.position[0])
    return out


def description(raw: bytes) -> dict[str, Any]:
    """The JSON of a ``run_description`` message (``std_msgs/String``, CDR)."""
    return json.loads(TYPES.deserialize_cdr(raw, "std_msgs/msg/String").data)


def tracking(client: Client, topic: str) -> dict[int, dict[str, float]]:
    return {log_time: json.loads(raw) for log_time, raw in client.messages[topic]}


def assert_equals_the_bag(client: Client, run: Any, ns: str, at_least: int) -> None:
    """Every state and tracking message received equals the bag's sample of the same stamp (a lockstep run does
    not wait for its recorder: a state or reference the recorder lost on a busy host is in its drop report, not
    compared)."""
    row = {int(s): i for i, s in enumerate(run.stamps_ns)}
    got, track = states(client, f"{ns}/joint_states"), tracking(client, f"{ns}/live/tracking")

    def lost(topic: str) -> int:
        return (run.recorder_stats["topics"][f"{ns}/{topic}"]["missing"] or 0) if run.recorder_stats else 0

    assert len([s for s in got if s not in row]) <= lost("joint_states"), (len(got), lost("joint_states"))
    got, track = {s: v for s, v in got.items() if s in row}, {s: m for s, m in track.items() if s in row}
    assert len(got) >= at_least and len(track) >= at_least, (len(got), len(track))
    assert all(got[s] == run.theta[row[s]] for s in got)
    no_ref = [s for s in track if not np.isfinite(run.theta_r[row[s]])]  # the recorder lost that reference
    assert len(no_ref) <= lost("reference"), (no_ref, lost("reference"))
    for s, m in track.items():
        i = row[s]
        assert m["t"] == s * 1e-9
        assert m["x_mm"] == run.x[i] * 1e3
        if s not in no_ref:
            assert m["error_um"] == run.error_m[i] * 1e6  # e = θ − θ_r, l_p of Table 1 (the run's)
            assert m["x_ref_mm"] == run.x_r[i] * 1e3


@pytest.mark.ros
def test_a_client_of_a_running_graph_gets_the_recorded_samples(start_node, start_graph, tmp_path: Path) -> None:
    axis = Axis("x", "fsmc", SINE, 1.0, tmp_path / "bag")
    # reliable subscriptions: on a busy machine best effort may lose a sample, and this test wants them all
    live = start_node("live", "--ros-args", "-p", "port:=0", "-p", "axes:=x", "-p", "qos:=reliable")
    url = served_url(live)
    topics = ["/x/joint_states", "/x/live/tracking", "/x/torque_command"]
    client = Client(url, topics)
    assert wait_until(lambda: len(client.channels) > 0, 30)
    assert set(client.channels) == set(lc.channels(["/x"]))  # every channel, advertised from the start
    assert client.channels["/x/joint_states"]["schemaEncoding"] == "ros2msg"
    # the live node's subscriptions count in the gates as a caller's listeners: the run waits for them
    spec = recorded_graph([axis])
    listen = tuple(("x", t) for t in ("joint_states", "reference", "torque_command", "controller_state"))
    procs = start_graph(GraphSpec(spec.nodes, listeners=listen))
    assert procs["x.plant"].wait(120) == 0, procs["x.plant"].log()
    recorder = procs["recorder_bag"]
    recorder.signal()
    assert recorder.wait(30) == 0, recorder.log()
    assert wait_until(lambda: len(client.messages["/x/live/tracking"]) >= 1001, 10), {
        t: len(m) for t, m in client.messages.items()}  # fmt: skip
    client.close()
    run = load(tmp_path / "bag", namespace="/x")
    assert_equals_the_bag(client, run, "/x", at_least=1001)  # every sample, k = 0 … 1000
    assert len(client.messages["/x/torque_command"]) >= 1000
    assert live.poll() is None  # still serving


@pytest.mark.ros
def test_clients_connecting_mid_run_or_dropping_leave_the_loop_unchanged(
    start_node, start_graph, tmp_path: Path
) -> None:
    """A lockstep run with the live node beside it: one client drops (TCP reset) mid-run, another connects
    after it; the bag has every sample, bit for bit the offline loop, and the plant missed nothing. The late
    client gets the run's latched ``run_description`` all the same, one message of each node, although every
    node published it before that client connected."""
    duration = 4.0
    axis = Axis("x", "smc", SINE, duration, tmp_path / "bag")
    spec = recorded_graph([axis])
    live = NodeSpec("live", {"port": 0, "axes": "x"}, name="live")
    listen = tuple(("x", t) for t in ("joint_states", "reference", "torque_command", "controller_state"))
    procs = start_graph(GraphSpec((*spec.nodes, live), listeners=listen))
    url = served_url(procs["live"])
    dropped = Client(url, ["/x/joint_states", "/x/live/tracking"])
    assert wait_until(lambda: len(dropped.messages["/x/live/tracking"]) > 50, 60), procs["x.plant"].log()
    dropped.abort()
    late = Client(url, ["/x/joint_states", "/x/live/tracking", "/x/run_description"])
    plant = procs["x.plant"]
    assert plant.wait(180) == 0, plant.log()
    procs["recorder_bag"].signal()
    assert procs["recorder_bag"].wait(30) == 0
    n = round(duration * 1000) + 1
    # the run's last state reaches the late client (best effort: on a busy host it may not, and is not required)
    wait_until(lambda: (n - 1) * 1_000_000 in states(late, "/x/joint_states"), 5)
    late.close()
    assert f"done after {n - 1} samples" in plant.log(), plant.log()  # steps k = 0 … n − 2, state n − 1 last
    assert re.search(r"missed 0, late 0, watchdog 0", plant.log()), plant.log()
    run = load(tmp_path / "bag", namespace="/x")
    assert np.array_equal(np.rint(run.t * 1000.0)[:n], np.arange(n))
    offline = sim.run("smc", SINE, duration, start_on_reference=True)
    np.testing.assert_array_equal(run.x[: n - 1], offline.x)
    assert procs["live"].poll() is None, procs["live"].log()  # the drop did not take the server down
    assert_equals_the_bag(late, run, "/x", at_least=100)  # the late client got the rest of the run
    # latched: published at the start, before the late client connected, and still sent to it, once per node
    nodes = [description(raw)["node"] for _, raw in late.messages["/x/run_description"]]
    assert sorted(nodes) == ["controller", "plant", "reference"], nodes
    assert description(late.messages["/x/run_description"][nodes.index("controller")][1])["controller"] == "smc"


@pytest.mark.ros
def test_play_live_serves_a_bag_as_a_live_run(start_node, tmp_path: Path) -> None:
    from ballscrew_ros.bag.export import write_run

    src, k = tmp_path / "src", np.arange(500)
    theta = 0.3 * np.sin(k / 50)
    write_run(src, k / 1000, theta, theta + 1e-4 * np.cos(k), np.sin(k), controller_state={"s": -1.0 * k},
              description={"controller": "smc"})  # fmt: skip
    play = start_node("play", str(src), "--live", "--live-port", "0", "--loop")
    client = Client(served_url(play), ["/joint_states", "/live/tracking", "/run_description"])
    assert wait_until(lambda: len(client.messages["/live/tracking"]) >= 1200, 90), play.log()
    client.close()
    assert play.stop() == 0, play.log()
    run = load(src)
    assert_equals_the_bag(client, run, "", at_least=500)  # over a loop: every sample of the bag
    assert {json.loads(TYPES.deserialize_cdr(raw, "std_msgs/msg/String").data)["controller"]
            for _, raw in client.messages["/run_description"]} == {"smc"}  # fmt: skip


async def _handshake(url: str, subprotocols: list[str]) -> str | int | None:
    """The subprotocol the server chose for a client offering ``subprotocols``, or the HTTP status refusing it."""
    try:
        async with websockets.connect(url, subprotocols=subprotocols) as ws:
            return ws.subprotocol
    except websockets.InvalidStatus as exc:
        return exc.response.status_code


@pytest.mark.ros
def test_the_server_speaks_the_subprotocol_doc_live_names(start_node) -> None:
    """``foxglove.sdk.v1`` only: a client offering only the older ``foxglove.websocket.v1`` is refused with HTTP
    400 (and the server goes on serving), one offering both gets the new one; doc/live.md says so."""
    live = start_node("live", "--ros-args", "-p", "port:=0")
    url = served_url(live)
    assert asyncio.run(_handshake(url, ["foxglove.sdk.v1"])) == "foxglove.sdk.v1"
    assert asyncio.run(_handshake(url, ["foxglove.websocket.v1"])) == 400
    assert asyncio.run(_handshake(url, ["foxglove.websocket.v1", "foxglove.sdk.v1"])) == "foxglove.sdk.v1"
    assert live.poll() is None, live.log()
    doc = " ".join((ROOT / "doc" / "live.md").read_text().split())
    assert "subprotocol `foxglove.sdk.v1`" in doc and "`foxglove.websocket.v1`" in doc and "HTTP 400" in doc


@pytest.mark.ros
def test_a_taken_port_is_a_one_line_error(start_node) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        proc = start_node("live", "--ros-args", "-p", f"port:={taken.getsockname()[1]}")
        assert proc.wait(60) == 2
    log = proc.log().strip().splitlines()
    assert log[-1].startswith("error: cannot serve on 127.0.0.1:") and "Traceback" not in proc.log(), log


@pytest.mark.ros
def test_a_malformed_diagnostics_message_is_counted_and_the_node_keeps_serving(start_node, ros_node) -> None:
    """``/diagnostics`` messages with a valid stamp but a truncated body (rosbags raises SerdeError on it) and
    one stamped before t = 0 are not served: the first is said at once (WARN), the count when the node stops
    (exit 0, no traceback); whole messages after them are served unchanged."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.serialization import serialize_message
    from rosbags.serde import SerdeError

    live = start_node("live", "--ros-args", "-p", "port:=0")
    client = Client(served_url(live), ["/diagnostics"])
    status = DiagnosticStatus(name="plant", hardware_id="/", message="ok",
                              values=[KeyValue(key="latency_p50_us", value="12.0")])  # fmt: skip
    msg = DiagnosticArray(status=[status])
    msg.header.stamp.sec = 3
    whole = serialize_message(msg)
    truncated = whole[: len(whole) // 2]
    for raw in (truncated, truncated + bytes(-len(truncated) % 4)):  # as published, as DDS may pad it
        assert stamp_ns(raw) == 3_000_000_000
        with pytest.raises(SerdeError):
            TYPES.deserialize_cdr(raw, "diagnostic_msgs/msg/DiagnosticArray")
    early = bytearray(whole)
    struct.pack_into("<i", early, 4, -1)  # t = -1 s
    pub = ros_node.create_publisher(DiagnosticArray, "/diagnostics", 10)
    assert wait_until(lambda: pub.get_subscription_count() >= 1, 30), live.log()
    for raw in (truncated, truncated, bytes(early)):
        pub.publish(raw)
    said = "ignoring a malformed message on /diagnostics ("
    assert wait_until(lambda: said in live.log(), 20), live.log()
    assert live.log().count(said) == 1, live.log()  # said once, then counted
    # still serving: whole messages reach the client (published until its subscription is in place)
    assert wait_until(lambda: pub.publish(whole) or len(client.messages["/diagnostics"]) >= 3, 30, 0.1)
    client.close()
    assert all(log_time == 3_000_000_000 and raw.rstrip(b"\0") == whole.rstrip(b"\0")
               for log_time, raw in client.messages["/diagnostics"]), client.messages["/diagnostics"]  # fmt: skip
    assert live.poll() is None, live.log()
    live.signal()
    assert live.wait(30) == 0, live.log()
    log = live.log()
    assert "ignored 3 malformed messages (/diagnostics 3)" in log and "Traceback" not in log, log


# ---------------------------------------------------------------------------------------------- pure parts


def test_the_latch_sends_a_late_subscriber_the_last_message_of_each_publisher() -> None:
    """The live node's :class:`~ballscrew_ros.nodes.live.Latch` on a real foxglove-sdk server and a real client:
    a publisher's newer message replaces its older one, at most ``depth`` publishers are kept (the one heard from
    longest ago goes), and a client subscribing afterwards gets each kept message once, with its log time."""
    import foxglove

    from ballscrew_ros.nodes.live import Latch

    latch, ctx = Latch(depth=2), foxglove.Context()
    server = foxglove.start_server(port=0, server_listener=latch, context=ctx)
    try:
        channel = foxglove.Channel("/latched", message_encoding="json", context=ctx)
        for publisher, data, t in (("a", b"1", 10), ("b", b"2", 20), ("a", b"3", 30), ("c", b"4", 40)):
            latch.log(channel, publisher, data, t)
        late = Client(f"ws://127.0.0.1:{server.port}", ["/latched"])
        assert wait_until(lambda: len(late.messages["/latched"]) >= 2, 10), late.messages
        time.sleep(0.2)  # and nothing more
        late.close()
    finally:
        server.stop()
    assert late.messages["/latched"] == [(30, b"3"), (40, b"4")]  # b (heard from longest ago) went


def test_tracker_pairs_states_and_references_in_either_order_and_decimates() -> None:
    from ballscrew_ros.wire.cdr import TrajectoryWriter, encode_joint_state

    T = 1_000_000
    tr = lc.Tracker(T, decimation=2)
    ref = TrajectoryWriter("screw", 4, T).write(0, [(0.1 * i, 0.0, 0.0) for i in range(4)])
    assert tr.on_state(encode_joint_state(0, ["screw"], [1.0])) is None  # its reference is still to come
    assert tr.on_reference(ref) == [lc.Sample(0, 1.0, 0.0)]
    assert tr.on_state(encode_joint_state(T, ["screw"], [2.0])) is None  # k = 1: decimated away
    s = tr.on_state(encode_joint_state(2 * T, ["screw"], [3.0]))
    assert s == lc.Sample(2 * T, 3.0, 0.2)
    t, e_um, x_mm, xr_mm = s.tracking(MECHANICS.l_p)
    assert (t, e_um, x_mm, xr_mm) == (2e-3, MECHANICS.l_p * (3.0 - 0.2) * 1e6, MECHANICS.l_p * 3e3,
                                      MECHANICS.l_p * 0.2 * 1e3)  # fmt: skip
    assert json.loads(lc.to_json(lc.TRACKING_FIELDS, (t, e_um, float("nan"), 1.0))) == {
        "t": t, "error_um": e_um, "x_mm": None, "x_ref_mm": 1.0}  # fmt: skip
    xy = lc.XYPairer(1.0)
    assert xy.add(1, lc.Sample(5, 2.0, 3.0)) is None
    assert xy.add(0, lc.Sample(5, 1.0, 4.0)) == (5e-9, 1e3, 2e3, 4e3, 3e3)


def test_latency_comes_from_the_plant_statuses() -> None:
    plant = [("latency_us_p50", "120.5"), ("latency_us_p99", "300"), ("x", "'a'")]
    statuses = [("/x/controller", "/x", [("latency_us_p50", "9")]), ("/x/plant", "/x", plant)]
    ((ns, values),) = lc.latency_of(statuses).items()
    assert ns == "/x" and values[:2] == (120.5, 300.0) and np.isnan(values[2])


def _foxglove_paths(node: Any) -> list[str]:
    if isinstance(node, dict):
        out = [v["value"] for k, v in node.items() if k == "xAxisPath"]
        out += [p["value"] for p in node.get("paths", [])]
        return out + [p for v in node.values() for p in _foxglove_paths(v)]
    return [p for v in node for p in _foxglove_paths(v)] if isinstance(node, list) else []


def _has_field(topic: str, field: str, served: dict[str, str]) -> bool:
    """Whether ``field`` (a message path after the topic, or a PlotJuggler series suffix) is in the channel."""
    kind = served[topic]
    if kind == "json":
        return field in lc.derived_schema(topic)["properties"]
    head = re.split(r"[.\[/]", field)[0]
    return head in TYPES.types[kind].__dataclass_fields__


def test_the_foxglove_layout_names_only_served_channels_and_fields() -> None:
    layout = json.loads((LAYOUTS / "ballscrew.foxglove.json").read_text())
    assert {"configById", "layout"} <= set(layout)
    paths = _foxglove_paths(layout["configById"])
    served = lc.channels(["/"]) | lc.channels(["/x", "/y"])
    assert len(paths) >= 8
    for path in paths:
        topic, _, field = path.partition(".")
        assert topic in served and _has_field(topic, field, served), path
    plots = [c for c in layout["configById"].values() if c.get("xAxisVal") == "custom"]
    assert [c["xAxisPath"]["value"] for c in plots] == ["/live/xy.x_mm"]  # the §7 circle, X against Y


def test_the_plotjuggler_layout_names_only_served_series() -> None:
    root = ET.parse(LAYOUTS / "ballscrew.plotjuggler.xml").getroot()
    curves = root.findall(".//plot/curve")
    names = [c.get(a) for c in curves for a in ("name", "curve_x", "curve_y") if c.get(a)]
    names = [n for n in names if n.startswith("/")]  # an XY curve's name is a label
    served = lc.channels(["/"]) | lc.channels(["/x", "/y"])
    assert len(names) >= 8 and any(p.get("mode") == "XYPlot" for p in root.iter("plot"))
    for name in names:
        # PlotJuggler's series names: <topic>/<joint>/<position|effort> for a JointState, <topic>/<key> for
        # JSON, /diagnostics/<hardware_id>/<status name>/<key>
        topic = max((t for t in served if name.startswith(t + "/")), key=len)
        rest = name[len(topic) + 1 :]
        if served[topic] == "sensor_msgs/msg/JointState":
            joint, field = rest.rsplit("/", 1)
            assert joint in ("screw", "s", "s_c", "u_eq", "u_switch", "torque") and field in (
                "position", "velocity", "effort"), name  # fmt: skip
        elif topic == "/diagnostics":
            assert rest.rsplit("/", 1)[-1] in lc.LATENCY_FIELDS, name
        else:
            assert _has_field(topic, rest, served), name
