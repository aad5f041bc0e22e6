"""Two-axis circle references and the offline circular test on the real closed loops (chapter §7)."""

import math

import numpy as np
import pytest

from ballscrew_ros.analysis.dbb.run import analyse_run
from ballscrew_ros.physics import MECHANICS
from ballscrew_ros.studies.circle import (
    analyse_circle,
    bidirectional,
    circle_frequency,
    circle_namespace,
    circle_namespaces,
    circle_references,
    load_circle,
    parse_circle_namespace,
    simulate_circle,
)

pytestmark = [pytest.mark.numeric, pytest.mark.slow]  # the long runs: ./scripts/test -m slow


@pytest.mark.parametrize("direction", ["cw", "ccw"])
def test_circle_references_trace_the_circle_in_the_commanded_direction(direction):
    x_ref, y_ref = circle_references(2.0, frequency_hz=0.25, direction=direction)
    t = np.linspace(0.0, 4.0, 401)
    x = np.array([MECHANICS.travel(x_ref.sample(ti).theta) for ti in t])
    y = np.array([MECHANICS.travel(y_ref.sample(ti).theta) for ti in t])
    w = 2.0 * math.pi * 0.25
    sign = 1.0 if direction == "ccw" else -1.0
    assert x == pytest.approx(2e-3 * np.cos(w * t), abs=1e-15)
    assert y == pytest.approx(sign * 2e-3 * np.sin(w * t), abs=1e-15)
    # velocities are exact: tangential speed R·ω everywhere
    vx = np.array([MECHANICS.travel(x_ref.sample(ti).omega) for ti in t])
    vy = np.array([MECHANICS.travel(y_ref.sample(ti).omega) for ti in t])
    assert np.hypot(vx, vy) == pytest.approx(np.full(t.size, 2e-3 * w), rel=1e-12)
    assert np.all(sign * (x * vy - y * vx) > 0.0)  # angular momentum sign = direction


def test_feed_to_frequency_and_input_checks():
    assert circle_frequency(10.0, 600.0) == pytest.approx(10.0 / (2 * math.pi * 10.0))
    x_ref, _ = circle_references(10.0, feed_mm_per_min=600.0)
    assert x_ref.frequency_hz == pytest.approx(1.0 / (2.0 * math.pi))
    with pytest.raises(ValueError, match="exactly one"):
        circle_references(1.0)
    with pytest.raises(ValueError, match="exactly one"):
        circle_references(1.0, feed_mm_per_min=10.0, frequency_hz=1.0)
    with pytest.raises(ValueError, match="direction"):
        circle_references(1.0, frequency_hz=1.0, direction="left")
    with pytest.raises(ValueError, match="radius_mm"):
        circle_frequency(0.0, 10.0)
    with pytest.raises(ValueError, match="feed"):
        circle_frequency(1.0, float("nan"))
    with pytest.raises(ValueError, match="duration"):
        simulate_circle("smc", 1.0, 1.0, "cw", duration=1.5)


@pytest.fixture(scope="module", params=["smc", "csmc", "fsmc"])
def circles(request):
    """CW and CCW runs of a 1 mm circle at 1 Hz (377 mm/min) on 1 kHz loops: one run-in turn, one measured."""
    return {d: simulate_circle(request.param, 1.0, 1.0, d) for d in ("cw", "ccw")}


def test_the_reference_path_itself_is_a_perfect_circle(circles):
    p = circles["ccw"]
    t, keep = p.t, p.t >= p.settle
    res = analyse_run(t[keep], p.x_ref[keep], p.y_ref[keep], p.radius, "ccw")
    assert res.circular_deviation < 1e-12
    assert abs(res.mean_radius_deviation) < 1e-12


def test_circular_test_gives_finite_figures_and_spikes_after_the_reversals(circles):
    test = bidirectional(circles["cw"], circles["ccw"])
    figures = [test.bidirectional_deviation, test.hysteresis, test.lag, test.lag_ellipse, test.square_ellipse]
    for run in (test.cw, test.ccw):
        figures += [run.circular_deviation, run.mean_radius_deviation, *run.centre_offset, run.feed]
        figures += [v for sp in run.spikes for v in (sp.height, sp.width, sp.depth, sp.peak_angle)]
        assert np.all(np.isfinite(run.deviation))
        # the feed is measured (R·mean angular rate of the path), so a lag that changes across the window moves it
        assert run.feed == pytest.approx(2 * math.pi * 1e-3, rel=2e-3)
        assert run.turns == pytest.approx(1.0, abs=0.01)
        # stick motion: at every axis reversal the path bulges outward *after* the reversal, in the direction of
        # travel (the stuck axis lags while the other one carries on). The search zone also covers 10° before
        # the reversal, so a spike that peaked before it, or no spike at all, fails here.
        sign = 1.0 if run.direction == "ccw" else -1.0
        assert len(run.spikes) == 4
        for sp in run.spikes:
            after = math.degrees(sign * ((sp.peak_angle - sp.reversal_angle + math.pi) % (2 * math.pi) - math.pi))
            assert sp.height > 0.0 and 0.0 < after <= 35.0, (sp, after)
    assert np.all(np.isfinite(figures))


def test_circle_run_round_trips_through_npz(circles, tmp_path):
    p = circles["cw"]
    p.save(tmp_path / "cw.npz")
    q = load_circle(tmp_path / "cw.npz")
    assert q.describe() == p.describe()
    assert np.array_equal(q.x, p.x) and np.array_equal(q.y, p.y) and np.array_equal(q.t, p.t)
    assert analyse_circle(q).circular_deviation == analyse_circle(p).circular_deviation
    np.savez(tmp_path / "other.npz", t=p.t)
    with pytest.raises(ValueError, match="not a circle run"):
        load_circle(tmp_path / "other.npz")


# ------------------------------------------------------------------------------------ the dbb command
def write_two_axis_bag(folder, p):
    """A two-axis bag (namespaces /x, /y) of a circle run, with the real writer and Jazzy message types."""
    from ballscrew_ros.bag.writer import BagWriter, typestore
    from ballscrew_ros.wire.topics import JOINT_STATES, REFERENCE

    ts = typestore()
    T = ts.types
    Time, Header, JointState = (
        T["builtin_interfaces/msg/Time"],
        T["std_msgs/msg/Header"],
        T["sensor_msgs/msg/JointState"],
    )
    Traj, Point = T["trajectory_msgs/msg/JointTrajectory"], T["trajectory_msgs/msg/JointTrajectoryPoint"]
    Duration = T["builtin_interfaces/msg/Duration"]
    l_p = MECHANICS.l_p
    with BagWriter(folder, threaded=False) as w:
        for ns, pos, ref, tq in (("x", p.x, p.x_ref, p.torque_x), ("y", p.y, p.y_ref, p.torque_y)):
            hj = w.add_topic(f"/{ns}/{JOINT_STATES.name}", JOINT_STATES.msgtype, qos=JOINT_STATES.qos())
            hr = w.add_topic(f"/{ns}/{REFERENCE.name}", REFERENCE.msgtype, qos=REFERENCE.qos())
            for k, tk in enumerate(p.t):
                ns_t = round(tk * 1e9)
                hdr = Header(stamp=Time(sec=ns_t // 10**9, nanosec=ns_t % 10**9), frame_id="")
                one = np.array([pos[k] / l_p])
                js = JointState(
                    header=hdr, name=["screw"], position=one, velocity=np.zeros(1), effort=tq[k : k + 1]
                )
                w.put(hj, ns_t, bytes(ts.serialize_cdr(js, JOINT_STATES.msgtype)))
                pt = Point(positions=np.array([ref[k] / l_p]), velocities=np.zeros(1), accelerations=np.zeros(1),
                           effort=np.zeros(0), time_from_start=Duration(sec=0, nanosec=0))  # fmt: skip
                msg = Traj(header=hdr, joint_names=["screw"], points=[pt])
                w.put(hr, ns_t, bytes(ts.serialize_cdr(msg, REFERENCE.msgtype)))


def test_dbb_command_reads_npz_runs_and_plots(circles, tmp_path, capsys):
    from ballscrew_ros.__main__ import main

    for d, p in circles.items():
        p.save(tmp_path / f"{d}.npz")
    png = tmp_path / "dbb.png"
    assert main(["dbb", str(tmp_path / "cw.npz"), str(tmp_path / "ccw.npz"), "--plot", str(png), "--detail"]) == 0
    out = capsys.readouterr().out
    test = bidirectional(circles["cw"], circles["ccw"])
    assert f"bidirectional G(b) = {test.bidirectional_deviation * 1e6:.3f} µm" in out
    assert f"{test.cw.circular_deviation * 1e6:.3f}" in out and f"{test.ccw.circular_deviation * 1e6:.3f}" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_dbb_command_reads_a_two_axis_bag(circles, tmp_path, capsys):
    from ballscrew_ros.cli.dbb import main
    from ballscrew_ros.studies.circle_runs import load_run

    p = circles["ccw"]
    write_two_axis_bag(tmp_path / "bag", p)
    run = load_run(str(tmp_path / "bag"))
    assert (run.direction, run.radius, run.frequency_hz) == ("ccw", pytest.approx(p.radius, rel=1e-9),
                                                            pytest.approx(p.frequency_hz, rel=1e-6))  # fmt: skip
    assert np.allclose(run.x, p.x, atol=1e-15) and np.allclose(run.y, p.y, atol=1e-15)
    direct = analyse_circle(p)
    assert analyse_circle(run).circular_deviation == pytest.approx(direct.circular_deviation, rel=1e-9)
    assert main([str(tmp_path / "bag"), "--detail"]) == 0
    assert f"G = {direct.circular_deviation * 1e6:.3f} µm" in capsys.readouterr().out


def test_dbb_command_reports_bad_input(tmp_path, capsys):
    from ballscrew_ros.cli.dbb import main

    assert main([str(tmp_path / "missing")]) == 1
    assert "error:" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([])


def test_mismatched_axes_give_a_direction_dependent_ellipse_that_both_lag_estimates_agree_on():
    """CSMC with λ = 50/s on y against 150/s on x (1 mm, 1 Hz, 1 kHz): a servo mismatch between the axes."""
    from ballscrew_ros.control import ControllerConfig
    from ballscrew_ros.studies.circle import circular_test

    base = ControllerConfig.for_controller("csmc")
    matched, _, _ = circular_test("csmc", 1.0, 1.0)
    mismatched, _, _ = circular_test("csmc", 1.0, 1.0, y_config=base.replace(lam=50.0))
    assert mismatched.lag_ellipse > 10.0 * matched.lag_ellipse
    for run in (mismatched.cw, mismatched.ccw):  # the time-domain (first-harmonic) lag tells the same story
        assert run.axis_lag == pytest.approx(mismatched.lag, rel=0.1)
    # the CW and CCW ellipses are crossed (45° vs 135°), which is what tells a lag from a squareness error
    orient = sorted(math.degrees(r.ellipse.orientation) for r in (mismatched.cw, mismatched.ccw))
    assert orient[0] < 90.0 < orient[1]


@pytest.mark.parametrize(
    ("direction", "frequency", "name"),
    [("ccw", 0.5, "ccw_0p5hz"), ("cw", 2.0, "cw_2hz"), ("cw", 0.25, "cw_0p25hz"), ("ccw", 1e-5, "ccw_1em05hz")],
)
def test_circle_namespace_names_a_circle_and_parses_back(direction, frequency, name):
    assert circle_namespace(direction, frequency) == name
    assert parse_circle_namespace(name) == (direction, frequency)
    assert parse_circle_namespace(f"/{name}/y") == (direction, frequency)


@pytest.mark.parametrize("bad", ["ccw_0.5hz", "up_1hz", "ccw_1", "ccw_01hz", "ccw_1p0hz", "cw_m0p5hz", "x", ""])
def test_parse_circle_namespace_rejects_other_names(bad):
    with pytest.raises(ValueError, match="not a circle namespace"):
        parse_circle_namespace(bad)


def test_circle_namespaces_are_the_prefixes_with_both_axes():
    spaces = ["/ccw_1hz/x", "/ccw_1hz/y", "/cw_1hz/x", "/x", "/y", "/cw_2hz/y"]
    assert circle_namespaces(spaces) == ["", "/ccw_1hz"]
