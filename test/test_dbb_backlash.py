"""The ball bar (§7) finds the backlash of §2.1: circles simulated on two-mass axes with a deadband.

Two independent axes (studies/circle.py) run SMC at 10 kHz (the near-continuous loop: at 1 kHz the laws' chatter
is several µm) around R = 5 mm at 0.5 Hz (942 mm/min), fed back from the screw (semi-closed loop). The tables'
guides get c_t = 5000 N·s/m of viscous friction, so a table's contact flips within ~2° of its velocity reversal
(atan(m·ω/c_t)); without guide friction a free table crosses the gap when its acceleration reverses, 90° away.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ballscrew_ros.analysis.dbb.backlash import lateral_play, lost_motion, play_shapes
from ballscrew_ros.analysis.dbb.format import format_report
from ballscrew_ros.physics.params import BacklashParams
from ballscrew_ros.studies.circle import analyse_circle, bidirectional, simulate_circle

pytestmark = [pytest.mark.numeric, pytest.mark.slow]  # the long runs: ./scripts/test -m slow

UM = 1e-6
GUIDES = 5000.0


def circle(law: str, bx: float, by: float, direction: str = "ccw"):
    cx = BacklashParams(backlash=bx, table_viscous=GUIDES)
    cy = BacklashParams(backlash=by, asymmetry=0.4, table_viscous=GUIDES)
    return simulate_circle(law, 5.0, 0.5, direction, rate_hz=10_000.0, coupling=cx, y_coupling=cy)


@pytest.fixture(scope="module")
def circles():
    return {(2, 5): circle("smc", 2 * UM, 5 * UM), (10, 0): circle("smc", 10 * UM, 0.0)}


@pytest.mark.parametrize(("bx", "by"), [(2, 5), (10, 0)])
def test_dbb_recovers_the_injected_backlash_of_each_axis_within_10_percent(circles, bx, by):
    path = circles[(bx, by)]
    run = analyse_circle(path)
    x, y = run.lost_motion
    assert x.backlash == pytest.approx(bx * UM, rel=0.1, abs=0.2 * UM)
    assert y.backlash == pytest.approx(by * UM, rel=0.1, abs=0.2 * UM)  # y's asymmetric gap: its total width
    assert math.isnan(x.lateral_play)  # one direction cannot tell play from stick motion
    # the steps are what the ball bar sees: the circle is offset by b/2 on either side of each axis' reversal
    assert run.circular_deviation > 0.8 * max(bx, by) * UM


def test_backlash_is_a_step_at_the_axis_own_reversals_not_a_spike(circles):
    """ΔR jumps outward by b_x across 0° and 180° and stays up: 25-40° after the reversal it is b_x·cos d above
    its level as far before (the circle's own shape taken out); across 90°, where y (no backlash) reverses, the
    stick-motion spike of y returns to the circle."""
    run = analyse_circle(circles[(10, 0)])
    phi, dev = run.angles, run.deviation
    steps = run.lost_motion[0].backlash * play_shapes(phi, "ccw")[:, 0]
    fit = np.column_stack([np.ones_like(phi)] + [f(k * phi) for k in (1, 2) for f in (np.cos, np.sin)])
    coef, *_ = np.linalg.lstsq(fit, dev - steps, rcond=None)
    resid = dev - fit @ coef  # the steps and the spikes

    def jump(r: float, resid: np.ndarray) -> tuple[float, float]:
        d = (phi - r + math.pi) % (2 * math.pi) - math.pi
        ahead = (d > math.radians(25)) & (d < math.radians(40))
        behind = (d > -math.radians(40)) & (d < -math.radians(25))
        return resid[ahead].mean() - resid[behind].mean(), np.cos(d[ahead]).mean()

    for r in (0.0, math.pi):
        step, cos_d = jump(r, resid)
        assert step == pytest.approx(10 * UM * cos_d, rel=0.1)
    for r in (0.5 * math.pi, 1.5 * math.pi):
        assert abs(jump(r, resid - steps)[0]) < 1 * UM  # a tenth of the x step


def test_lateral_play_from_a_cw_ccw_pair_is_zero_without_play_and_recovered_when_injected():
    """FSMC circles CW and CCW on rigid axes; then the same paths with a lateral play added: x displaced by
    −p_x/2·sgn(ẏ_r) and y by −p_y/2·sgn(ẋ_r), as a loose gib would move them when the other axis reverses."""
    cw, ccw = (simulate_circle("fsmc", 5.0, 0.5, d, rate_hz=10_000.0) for d in ("cw", "ccw"))
    test = bidirectional(cw, ccw)
    for p in test.lost_motion:
        assert abs(p.lateral_play) < 0.05 * UM and abs(p.backlash) < 0.5 * UM
    px, py = 3 * UM, -2 * UM
    played = []
    for path in (cw, ccw):
        w = 2 * math.pi * path.frequency_hz * (1.0 if path.direction == "ccw" else -1.0)
        sx, sy = np.sign(-w * np.sin(w * path.t)), np.sign(w * np.cos(w * path.t))  # signs of ẋ_r, ẏ_r
        played.append(replace(path, x=path.x - 0.5 * px * sy, y=path.y - 0.5 * py * sx))
    test_p = bidirectional(*played)
    (x, y), (x0, y0) = test_p.lost_motion, test.lost_motion
    assert x.lateral_play == pytest.approx(px, rel=0.1) and y.lateral_play == pytest.approx(py, rel=0.1)
    assert x.backlash == pytest.approx(x0.backlash, abs=0.1 * UM)  # the play does not leak into the backlash
    assert y.backlash == pytest.approx(y0.backlash, abs=0.1 * UM)
    assert "x backlash -0.2" in format_report(test_p) and "lateral play +2.9" in format_report(test_p)


def test_lost_motion_rejects_profiles_that_are_not_whole_turns():
    phi = np.linspace(0.0, math.pi, 900, endpoint=False)
    with pytest.raises(ValueError, match="whole-turn grid"):
        lost_motion(phi, np.zeros_like(phi), "ccw")
    grid = np.arange(1800) * (2 * math.pi / 1800)
    with pytest.raises(ValueError, match="finite"):
        lateral_play(grid, np.full(1800, np.nan), np.zeros(1800))
