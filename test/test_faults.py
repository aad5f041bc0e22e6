"""Fault-injection matrix (issue 7). Each case states what must survive and checks that nothing is lost.

Covered here: domain isolation. The other rows of the matrix (controller killed / restarted, malformed
commands, invalid parameters, recorder signals, plant restart) are listed in the issue and not yet written.
"""

from __future__ import annotations

import pytest
from conftest import Collector, _claim_domain, ros_args, wait_until

pytestmark = pytest.mark.ros


def test_two_domains_on_one_machine_do_not_see_each_other(start_node, ros_node, ros_domain: int) -> None:
    """Must survive: a graph in another ROS_DOMAIN_ID on the same machine. Its plant publishes joint_states
    for ever (lockstep, unanswered, resending), and this domain must receive none of it, while a plant in this
    domain is seen at once."""
    from sensor_msgs.msg import JointState

    other, lock = _claim_domain()
    try:
        assert other != ros_domain
        states = Collector(ros_node, JointState, "joint_states")
        foreign = start_node("plant", *ros_args(mode="lockstep", wait_for_subscribers=0, resend_period=0.05),
                             env={"ROS_DOMAIN_ID": str(other)})  # fmt: skip
        # the foreign plant is up and publishing (its log says it started) ...
        assert wait_until(lambda: "plant: starting" in foreign.log(), 30), foreign.log()
        assert wait_until(lambda: "republishing" in foreign.log(), 10), foreign.log()
        # ... yet nothing of it reaches this domain
        assert not wait_until(lambda: ros_node.count_publishers("/joint_states") > 0 or len(states) > 0, 2.0)
        # while a plant in this domain is seen: the check above could have failed
        local = start_node("plant", *ros_args(mode="lockstep", wait_for_subscribers=0, resend_period=0.05))
        assert wait_until(lambda: len(states) > 0, 30), local.log()
        assert ros_node.count_publishers("/joint_states") == 1
        assert foreign.poll() is None and local.poll() is None
    finally:
        lock.close()
