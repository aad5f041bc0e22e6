"""``run_node`` (:mod:`ballscrew_ros.nodes.spin`): a node whose middleware teardown hangs after its own close
still ends, with its exit code and one warning line, instead of waiting for its supervisor's SIGKILL."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time

import pytest

HANGS = textwrap.dedent(
    """
    import time
    from rclpy.node import Node
    from ballscrew_ros.nodes import spin

    class Hangs(Node):
        exit_code = 3

        def __init__(self, stop):
            super().__init__("hangs")
            stop.set()  # spin returns at once

        def close(self):
            print("closed", flush=True)

        def destroy_node(self):
            time.sleep(60)  # a teardown that never ends

    raise SystemExit(spin.run_node(Hangs, []))
    """
)


@pytest.mark.ros
def test_a_teardown_that_hangs_ends_the_process_with_its_code(ros_domain: int) -> None:
    from ballscrew_ros.nodes.spin import TEARDOWN_TIMEOUT

    t0 = time.monotonic()
    done = subprocess.run([sys.executable, "-c", HANGS], capture_output=True, text=True, timeout=60, check=False)
    took = time.monotonic() - t0
    assert done.returncode == 3, done.stderr
    assert done.stdout.strip() == "closed"
    assert "teardown took over" in done.stderr
    assert TEARDOWN_TIMEOUT <= took < 30.0  # not the 60 s hang
