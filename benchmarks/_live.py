"""``loop.py --live``: the live node beside the loop, and a Foxglove WebSocket client of everything it serves."""

from __future__ import annotations

import json
import re
import threading
import time
from pathlib import Path
from typing import IO

from ballscrew_ros.graph.spec import NodeSpec

NODE = NodeSpec("live", {"port": 0}, name="live")
"""The live node of the root axis on a free port (it prints the URL)."""
LISTENS = tuple(("", t) for t in ("joint_states", "reference", "torque_command", "controller_state"))
"""Its subscriptions, as a caller's listeners: the run starts once the live node is subscribed."""


class Client:
    """A client on the URL the live node wrote to ``log``, subscribed to every channel; ``received`` counts the
    messages. Connects in a thread of its own once the node serves; ``close()`` ends it."""

    def __init__(self, log: IO[bytes]) -> None:
        self.received, self._stop = 0, threading.Event()
        self._thread = threading.Thread(target=self._run, args=(log,), daemon=True)
        self._thread.start()

    def _run(self, log: IO[bytes]) -> None:
        from websockets.sync.client import connect

        url = None
        while url is None and not self._stop.wait(0.05):
            found = re.findall(rb"serving .* on (ws://\S+)", Path(f"/proc/self/fd/{log.fileno()}").read_bytes())
            url = found[-1].decode() if found else None
        if url is None:
            return
        from websockets.exceptions import ConnectionClosed

        with connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
            while not self._stop.is_set():
                try:
                    frame = ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                except ConnectionClosed:  # the live node ended with the run
                    return
                if isinstance(frame, str) and json.loads(frame)["op"] == "advertise":
                    subs = [{"id": c["id"], "channelId": c["id"]} for c in json.loads(frame)["channels"]]
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif isinstance(frame, bytes) and frame[:1] == b"\x01":
                    self.received += 1

    def close(self) -> int:
        time.sleep(0.2)
        self._stop.set()
        self._thread.join(5)
        return self.received
