"""ISO 230-4 circular-test analysis on synthetic paths with known injected errors (chapter §7)."""

import math

import numpy as np
import pytest

from ballscrew_ros.analysis.dbb.bidirectional import analyse_bidirectional, radius_shrink
from ballscrew_ros.analysis.dbb.fit import fit_circle
from ballscrew_ros.analysis.dbb.format import format_report, format_shrink
from ballscrew_ros.analysis.dbb.run import analyse_run, find_reversal_spikes, resample_deviation
from ballscrew_ros.analysis.dbb.types import GRID_POINTS

pytestmark = pytest.mark.numeric

R = 0.010  # 10 mm
F = 0.5  # Hz
W = 2.0 * math.pi * F
T = np.arange(0.0, 2.0 / F, 1e-3)  # two turns at 1 kHz
FWHM_TO_SIGMA = 1.0 / (2.0 * math.sqrt(2.0 * math.log(2.0)))
REVERSALS = (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi)


def path(
    direction,
    t=T,
    radius=R,
    lag=0.0,
    sx=1.0,
    sy=1.0,
    square=0.0,
    centre=(0.0, 0.0),
    spikes=None,
    width_deg=3.0,
    spike_shift=0.0,
):
    """x = R cos ωt, y = ±R sin ω(t − lag) with axis scales, a squareness term, centre offset and spikes."""
    s = 1.0 if direction == "ccw" else -1.0
    x = sx * radius * np.cos(W * t)
    y = sy * s * radius * np.sin(W * (t - lag)) + square * x
    if spikes is not None:
        phi, r = np.arctan2(y, x), np.hypot(x, y)
        sig = math.radians(width_deg) * FWHM_TO_SIGMA
        for h, a in zip(spikes, REVERSALS, strict=True):
            d = (phi - a - spike_shift + math.pi) % (2.0 * math.pi) - math.pi
            r = r + h * np.exp(-0.5 * (d / sig) ** 2)
        x, y = r * np.cos(phi), r * np.sin(phi)
    return x + centre[0], y + centre[1]


def run(direction, **kw):
    x, y = path(direction, **kw)
    return analyse_run(T, x, y, R, direction), (x, y)


def bidirectional(**kw):
    (cw, p_cw), (ccw, p_ccw) = run("cw", **kw), run("ccw", **kw)
    return analyse_bidirectional(cw, ccw, p_cw, p_ccw)


def test_centre_offset_is_recovered_and_removed():
    res, _ = run("ccw", centre=(30e-6, -12e-6))
    assert res.centre_offset == pytest.approx((30e-6, -12e-6), abs=1e-12)
    assert res.fit.radius == pytest.approx(R, rel=1e-12)
    assert res.circular_deviation < 1e-12
    assert np.max(np.abs(res.deviation)) < 1e-12


def test_radius_scale_gives_mean_radius_deviation():
    res, _ = run("cw", radius=R * (1.0 - 2e-4))
    assert res.mean_radius_deviation == pytest.approx(-2e-6, abs=1e-12)
    assert res.radial_deviation_max == pytest.approx(-2e-6, abs=1e-12)
    assert res.radial_deviation_min == pytest.approx(-2e-6, abs=1e-12)
    assert np.allclose(res.deviation, -2e-6, atol=1e-12)


def test_feed_and_turns_are_measured_from_the_path():
    res, _ = run("cw")
    assert res.angular_rate == pytest.approx(W, rel=1e-9)
    assert res.feed == pytest.approx(R * W, rel=1e-9)
    assert res.turns == pytest.approx(2.0, abs=1e-3)
    assert res.angles.size == GRID_POINTS
    assert np.diff(res.angles) == pytest.approx(np.full(GRID_POINTS - 1, math.radians(0.2)))


def test_axis_scale_mismatch_is_a_direction_independent_ellipse_on_the_axes():
    test = bidirectional(sx=1.0 + 1e-4)
    for res in (test.cw, test.ccw):
        assert res.ellipse.scale_ratio == pytest.approx(1.0 + 1e-4, rel=1e-12)
        assert res.ellipse.orientation == pytest.approx(0.0, abs=1e-9)
        assert res.ellipse.eccentricity_pv == pytest.approx(1e-6, rel=1e-9)
        assert res.circular_deviation == pytest.approx(1e-6, rel=1e-3)
    assert test.lag == pytest.approx(0.0, abs=1e-12)
    assert test.hysteresis < 1e-12


def test_lag_between_axes_flips_the_45_degree_ellipse_and_is_recovered():
    tau = 1e-3
    test = bidirectional(lag=tau)
    s = math.sin(W * tau)
    assert test.lag == pytest.approx(tau, rel=1e-6)
    assert test.lag_ellipse == pytest.approx(R * s, rel=1e-6)
    assert test.square_ellipse < 1e-12
    assert math.degrees(test.ccw.ellipse.orientation) == pytest.approx(135.0, abs=1e-6)
    assert math.degrees(test.cw.ellipse.orientation) == pytest.approx(45.0, abs=1e-6)
    g = R * (math.sqrt(1.0 + s) - math.sqrt(1.0 - s))  # exact semi-axes R·√(1 ± sin ωτ)
    for res in (test.cw, test.ccw):
        assert res.ellipse.eccentricity_pv == pytest.approx(g, rel=1e-9)
        assert res.circular_deviation == pytest.approx(g, rel=1e-5)
    # CW and CCW ellipses are crossed: the hysteresis is the whole ellipse, G(b) about the common centre too
    assert test.hysteresis == pytest.approx(g, rel=1e-3)
    assert test.bidirectional_deviation == pytest.approx(g, rel=1e-5)


def test_negative_lag_means_x_lags_y():
    assert bidirectional(lag=-2e-3).lag == pytest.approx(-2e-3, rel=1e-6)


def test_squareness_is_separated_from_lag():
    test = bidirectional(lag=0.5e-3, square=20e-6)
    assert test.lag == pytest.approx(0.5e-3, rel=1e-3)
    assert test.square_ellipse == pytest.approx(R * 20e-6, rel=1e-3)


@pytest.mark.parametrize(("direction", "shift_deg"), [("ccw", 0.0), ("ccw", 12.0), ("cw", -12.0), ("cw", 3.0)])
def test_reversal_spikes_of_known_height_and_width_on_top_of_ellipse_and_offset(direction, shift_deg):
    heights = (5e-6, 3e-6, 4e-6, 2e-6)
    shift = math.radians(shift_deg)
    res, _ = run(direction, spikes=heights, lag=0.3e-3, sx=1 + 5e-5, centre=(7e-6, 3e-6), spike_shift=shift)
    assert [sp.axis for sp in res.spikes] == ["x", "x", "y", "y"]
    by_angle = {round(math.degrees(sp.reversal_angle)): sp for sp in res.spikes}
    for h, a in zip(heights, REVERSALS, strict=True):
        sp = by_angle[round(math.degrees(a))]
        assert sp.height == pytest.approx(h, rel=0.01)
        assert math.degrees(sp.width) == pytest.approx(3.0, rel=0.02)
        assert abs(sp.depth) < 0.01 * h
        peak = math.degrees((sp.peak_angle - a - shift + math.pi) % (2 * math.pi) - math.pi)
        assert abs(peak) <= 0.2


def test_inward_spikes_are_dips_and_no_spike_reads_zero():
    res, _ = run("cw", spikes=(-1e-6,) * 4)
    assert all(sp.depth == pytest.approx(-1e-6, rel=0.01) for sp in res.spikes)
    assert all(sp.height < 1e-8 for sp in res.spikes)
    # a 31 µm lag ellipse alone is not a spike: only its O(δ²) 4th harmonic (< 0.1 % of the ellipse) remains
    clean, _ = run("ccw", lag=1e-3)
    pv = clean.ellipse.eccentricity_pv
    assert all(sp.height < 1e-3 * pv and sp.depth > -1e-3 * pv for sp in clean.spikes)


def test_resampling_averages_turns_and_follows_direction():
    t = np.linspace(0.0, 3.0 / F, 977)  # 3 turns, irregular w.r.t. the grid
    for direction in ("cw", "ccw"):
        x, y = path(direction, t=t, sx=1 + 1e-4)
        angles, dev = resample_deviation(x, y, (0.0, 0.0), R, direction)
        # the exact radius at polar angle φ of an x-stretched circle
        exact = 1.0 / np.sqrt((np.cos(angles) / (R * (1 + 1e-4))) ** 2 + (np.sin(angles) / R) ** 2) - R
        assert np.max(np.abs(dev - exact)) < 2e-9  # linear interpolation between 0.74° samples


def test_hysteresis_and_bidirectional_deviation_of_offset_radii():
    cw_x, cw_y = path("cw", radius=R + 1e-6)
    ccw_x, ccw_y = path("ccw")
    test = analyse_bidirectional(
        analyse_run(T, cw_x, cw_y, R, "cw"), analyse_run(T, ccw_x, ccw_y, R, "ccw"), (cw_x, cw_y), (ccw_x, ccw_y)
    )
    assert test.hysteresis == pytest.approx(1e-6, rel=1e-6)
    assert test.bidirectional_deviation == pytest.approx(1e-6, rel=1e-6)
    assert test.cw.circular_deviation < 1e-12 and test.ccw.circular_deviation < 1e-12
    text = format_report(test, "synthetic")
    assert "G(b) = 1.000 µm" in text and "hysteresis H = 1.000 µm" in text


def test_radius_shrink_against_feed():
    runs = [analyse_run(T / k, *path("ccw", radius=R - d), R, "ccw") for k, d in ((1, 1e-6), (2, 2e-6), (4, 4e-6))]
    shrink = radius_shrink(runs[::-1])
    assert shrink.feeds == pytest.approx([R * W, 2 * R * W, 4 * R * W], rel=1e-9)
    assert shrink.radius_deviations == pytest.approx([-1e-6, -2e-6, -4e-6], abs=1e-12)
    assert shrink.shrinks
    assert shrink.slope == pytest.approx(np.polyfit(shrink.feeds, shrink.radius_deviations, 1)[0])
    assert "True" in format_shrink(shrink)
    grows = radius_shrink([runs[0], analyse_run(T / 2, *path("ccw", radius=R + 1e-6), R, "ccw")])
    assert not grows.shrinks


def test_fit_circle_matches_known_circle_with_noise():
    rng = np.random.default_rng(1)
    phi = np.linspace(0, 2 * math.pi, 500, endpoint=False)
    x = 0.003 + 0.05 * np.cos(phi) + rng.normal(0, 1e-7, phi.size)
    y = -0.002 + 0.05 * np.sin(phi) + rng.normal(0, 1e-7, phi.size)
    fit = fit_circle(x, y)
    assert (fit.centre_x, fit.centre_y, fit.radius) == pytest.approx((0.003, -0.002, 0.05), abs=2e-8)
    assert fit.rms_residual == pytest.approx(1e-7, rel=0.1)


# ------------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_samples_are_rejected(bad):
    x, y = path("ccw")
    x = x.copy()
    x[100] = bad
    with pytest.raises(ValueError, match="non-finite"):
        analyse_run(T, x, y, R, "ccw")


def test_too_few_points_are_rejected():
    x, y = path("ccw", t=T[:10])
    with pytest.raises(ValueError, match="at least 16"):
        analyse_run(T[:10], x, y, R, "ccw")
    with pytest.raises(ValueError, match="at least 16"):
        fit_circle([0.0, 1.0, 0.0], [1.0, 0.0, -1.0])


def test_wrong_direction_partial_turn_and_shapes_are_rejected():
    x, y = path("ccw")
    with pytest.raises(ValueError, match="does not turn cw"):
        analyse_run(T, x, y, R, "cw")
    half = T < 0.5 / F
    with pytest.raises(ValueError, match="full turn"):
        analyse_run(T[half], x[half], y[half], R, "ccw")
    with pytest.raises(ValueError, match="differ in length"):
        analyse_run(T, x[:-1], y, R, "ccw")
    with pytest.raises(ValueError, match="strictly increasing"):
        analyse_run(T[::-1], x, y, R, "ccw")
    with pytest.raises(ValueError, match="radius"):
        analyse_run(T, x, y, -R, "ccw")
    with pytest.raises(ValueError, match="direction"):
        analyse_run(T, x, y, R, "clockwise")
    with pytest.raises(ValueError, match="one-dimensional"):
        analyse_run(T, np.stack([x, x]), y, R, "ccw")
    with pytest.raises(ValueError, match="single point"):
        fit_circle(np.ones(20), np.ones(20))


def lobed(direction, depth):
    """A path that turns in ``direction`` with a 3-lobed radius R·(1 + depth·cos 3ωt)."""
    s = 1.0 if direction == "ccw" else -1.0
    r = R * (1.0 + depth * np.cos(3.0 * W * T))
    return r * np.cos(W * T), s * r * np.sin(W * T)


@pytest.mark.parametrize("direction", ["cw", "ccw"])
def test_a_path_far_off_the_circle_is_refused_as_not_a_circle_not_as_the_wrong_direction(direction):
    # 0.4 R off the circle: still a circle test, in the commanded direction
    run_ = analyse_run(T, *lobed(direction, 0.4), R, direction)
    assert run_.angular_rate == pytest.approx(W, rel=1e-3)
    assert run_.circular_deviation == pytest.approx(0.8 * R, rel=1e-2)
    # 0.7 R off: the path passes 0.3 R from the centre (as SMC and FSMC at 4 Hz, R = 1 mm do at 1 kHz, when a
    # 600 N·m friction-feedforward spike throws an axis by a millimetre): refused for what it is
    with pytest.raises(ValueError, match="not a circle of R = 10 mm: it strays 7 mm"):
        analyse_run(T, *lobed(direction, 0.7), R, direction)


def test_bidirectional_and_shrink_input_checks():
    (cw, p_cw), (ccw, p_ccw) = run("cw"), run("ccw")
    with pytest.raises(ValueError, match="need a cw and a ccw"):
        analyse_bidirectional(ccw, cw, p_ccw, p_cw)
    with pytest.raises(ValueError, match="different feeds"):
        analyse_bidirectional(cw, analyse_run(T / 2, *p_ccw, R, "ccw"), p_cw, p_ccw)
    with pytest.raises(ValueError, match="two or more"):
        radius_shrink([cw])
    with pytest.raises(ValueError, match="same feed"):
        radius_shrink([cw, ccw])
    with pytest.raises(ValueError, match="after_deg"):
        find_reversal_spikes(cw.angles, cw.deviation, "cw", before_deg=10.0, after_deg=50.0)
    with pytest.raises(ValueError, match="direction"):
        find_reversal_spikes(cw.angles, cw.deviation, "up")
    with pytest.raises(ValueError, match="finite"):
        find_reversal_spikes(cw.angles, np.full_like(cw.angles, np.nan), "cw")


@pytest.mark.parametrize("direction", ["cw", "ccw"])
def test_first_harmonic_lag_and_gain_of_the_axes(direction):
    res, _ = run(direction, lag=1.5e-3, sy=1.0 - 2e-4, centre=(4e-6, -9e-6))
    assert res.axis_lag == pytest.approx(1.5e-3, rel=1e-6)
    assert res.axis_gain_ratio == pytest.approx(1.0 - 2e-4, abs=1e-8)
    clean, _ = run(direction)
    assert abs(clean.axis_lag) < 1e-9 and clean.axis_gain_ratio == pytest.approx(1.0, abs=1e-8)


def test_dbb_polar_plot_has_one_panel_per_controller_and_overlays_directions(tmp_path):
    import io

    import matplotlib.image as mpimg

    from ballscrew_ros.analysis.dbb.plot import dbb_figure, dbb_png

    panels = {"smc": bidirectional(lag=1e-3), "fsmc": bidirectional(spikes=(3e-6,) * 4), "one": run("cw")[0]}
    fig = dbb_figure(panels)
    polar = [ax for ax in fig.axes if ax.name == "polar"]
    assert [ax.get_title().split("\n")[0] for ax in polar] == ["smc", "fsmc", "one"]
    assert [len([ln for ln in ax.get_lines() if ln.get_label() in ("CW", "CCW")]) for ax in polar] == [2, 2, 1]
    # shared scale: 1-2-5 step at or above the largest |ΔR| (15.7 µm of the lag ellipse)
    assert all(ax.get_ylim() == pytest.approx((-20.0, 20.0)) for ax in polar)
    data = dbb_png(panels, tmp_path / "dbb.png", title="synthetic")
    assert (tmp_path / "dbb.png").read_bytes() == data
    image = mpimg.imread(io.BytesIO(data), format="png")
    assert image.shape[:2] == (480, 3 * 420)
    with pytest.raises(ValueError, match="at least one panel"):
        dbb_figure({})
    with pytest.raises(ValueError, match="scale_um"):
        dbb_figure(panels, scale_um=-1.0)
