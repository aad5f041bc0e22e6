"""A controller whose process stalled, without ROS: the realtime loop replayed in Python around the node's own
:class:`ControlLoop` (pairing, admission, law), the plant applying only fresh answers (its watchdog).

The plant keeps its 1 kHz schedule; the controller stops for 2 s on a 1 mm sine. On the resume the transport
delivers the missed states in order, three per period, until it has caught up with the live edge: the delivery
the nodes were seen to get. Answering that backlog winds the law up on samples whose answers the plant no longer
applies, then throws the axis once the answers are fresh again; the resynchronised law skips it and starts at
the live edge on its sliding surface.
"""

from __future__ import annotations

import numpy as np
import pytest

from ballscrew_ros.control import make_controller
from ballscrew_ros.loop.control_loop import ControlLoop, config_from_params
from ballscrew_ros.loop.trajectory import ReferenceSample, make_reference
from ballscrew_ros.physics.axis import BallScrewPlant
from ballscrew_ros.physics.params import MECHANICS

pytestmark = pytest.mark.numeric

T, T_NS = 1e-3, 1_000_000
VALUES = {"controller": "smc", "rate_hz": 1000.0, "z_hat0": 0.0, "max_gap": 0.1}
STOP, RESUME, END = 1000, 3000, 5500  # wall-clock periods
WATCHDOG = 5  # periods: an answer older than this is not applied (the plant's command_timeout)
CATCH_UP = 3  # states delivered per period after the resume, until the live edge (at period 4000)


def _run(law: str, stall_seen: bool) -> tuple[np.ndarray, ControlLoop]:
    """Tracking error (m of travel) per period, and the loop. ``stall_seen``: the stall watch reports the stall
    at the resume (it does when the stall is longer than max_gap)."""
    loop = ControlLoop({**VALUES, "controller": law}, 1000, lambda _m: None, lambda _m: None, lambda _k: None)
    ref = make_reference("sine", amplitude_mm=1.0, frequency_hz=1.0)
    plant = BallScrewPlant()
    states: dict[int, tuple[float, float]] = {}
    answers: dict[int, float] = {}  # sample → torque, as received by the plant
    error = np.empty(END)
    next_state = 0  # the next state the controller takes
    for w in range(END):
        theta, omega, _ = plant.state
        states[w] = (theta, omega)
        r = ref.sample(w * T)
        error[w] = (theta - r.theta) * MECHANICS.l_p
        if w == RESUME and stall_seen:
            loop.stalled()
        if not STOP <= w < RESUME:  # the controller runs: it takes the states the transport delivers now
            last = w if w < STOP else min(w, next_state + CATCH_UP - 1)
            for k in range(next_state, last + 1):
                recv = w * T_NS + 100_000 + (k - next_state) * 1_000  # in this period, in order
                if not loop.admit(k, recv):
                    continue
                out = loop.pairing.state(k, *states[k])
                if out.reset:
                    loop.reset()
                loop.pairing.reference(k, ReferenceSample(*ref.sample(k * T)))
                for pair in loop.pairing.drain():
                    answers[pair.k] = loop.answer(pair)[0]
            next_state = last + 1
        fresh = [answers[k] for k in range(w - WATCHDOG, w + 1) if k in answers]
        plant.step(fresh[-1] if fresh else 0.0, T)
    return error, loop


@pytest.mark.fault("controller stalled")
@pytest.mark.parametrize("law", ["smc", "csmc", "fsmc"])
def test_a_stalled_law_resynchronises_at_the_live_edge_and_does_not_throw_the_axis(law: str) -> None:
    error, loop = _run(law, stall_seen=True)
    during = np.abs(error[STOP:RESUME]).max()
    after = np.abs(error[RESUME:]).max()
    assert loop.counts["stalls"] == 1 and loop.counts["resyncs"] == 1, loop.counts
    assert after <= during + 1e-6, (during, after)
    assert np.abs(error[-500:]).max() < 50e-6  # tracking again
    # the contrast: the same stall unseen, the backlog answered
    error, loop = _run(law, stall_seen=False)
    assert loop.counts["stalls"] == 0
    assert np.abs(error[RESUME:]).max() > 3 * during, (during, np.abs(error[RESUME:]).max())


@pytest.mark.fault("controller stalled")
def test_resync_puts_the_law_on_its_sliding_surface() -> None:
    """ξ chosen so that s = 0 (eq 8) at the resynchronising sample, ẑ at eq (1)'s steady state."""
    law = make_controller("smc", config_from_params(VALUES))
    ref = ReferenceSample(1e-3, 2e-3, 0.0)
    law.resync(0.5, -0.2, ref)
    out = law.compute(0.0, 0.5, -0.2, ref)
    assert abs(out.s) < 1e-12
    fsmc = make_controller("fsmc", config_from_params({**VALUES, "controller": "fsmc"}))
    fsmc.resync(0.5, 0.0, ReferenceSample(0.0, 0.0, 0.0))
    assert fsmc.z_hat == 0.0  # at rest: no deflection


@pytest.mark.fault("controller stalled")
def test_a_lockstep_plant_asking_again_gets_the_law_as_it_was() -> None:
    """After a stall a lockstep plant resends its pending state: it is answered with the law untouched (no time
    passed), exactly as without the stall."""
    ref = ReferenceSample(1e-3, 0.0, 0.0)
    plain, _ = _lockstep(stall_at=None, ref=ref)
    stalled, loop = _lockstep(stall_at=5, ref=ref)
    assert stalled == plain and loop.counts["resyncs"] == 0 and loop.counts["skipped"] == 0, loop.counts


def _lockstep(stall_at: int | None, ref: ReferenceSample) -> tuple[list[float], ControlLoop]:
    loop = ControlLoop(dict(VALUES), 1000, lambda _m: None, lambda _m: None, lambda _k: None)
    torques, recv = [], 0
    for k in range(10):
        loop.pairing.reference(k, ref)
        if k == stall_at:
            loop.stalled()
            recv += 500 * T_NS
            assert not loop.admit(k, recv)  # skipped: it could be the backlog of a realtime plant
            recv += 500 * T_NS  # the resend
        recv += 200_000
        assert loop.admit(k, recv)
        out = loop.pairing.state(k, 1e-4 * k, 0.0)
        torques += [loop.answer(p)[0] for p in out.pairs]
    return torques, loop
