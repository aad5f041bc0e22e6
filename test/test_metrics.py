"""Metrics on synthetic signals with known answers."""

import math

import numpy as np
import pytest

from ballscrew_ros.analysis import metrics

pytestmark = pytest.mark.numeric


def test_basic_figures():
    t = np.linspace(0.0, 1.0, 1001)
    e = 2e-6 * np.sin(2 * math.pi * 5 * t)  # 2 µm amplitude
    u = np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0)
    f = metrics.summarize(t, e, u)
    assert f["max_error_um"] == pytest.approx(2.0, rel=1e-3)
    assert f["rms_error_um"] == pytest.approx(2.0 / math.sqrt(2), rel=1e-2)
    assert f["chatter"] == pytest.approx(2.0 * 1000)
    assert f["max_torque"] == 1.0 and abs(f["rest_torque_mean"]) < 0.01


def test_reversal_peak_and_decay():
    t = np.linspace(0.0, 3.9, 3901)
    v = np.cos(2 * math.pi * 0.5 * t)  # reversals at 0.5, 1.5, 2.5, 3.5 s
    assert np.allclose(metrics.reversals(t, v), [0.5, 1.5, 2.5, 3.5], atol=1e-9)
    e = np.zeros_like(t)
    for tr in (0.5, 1.5, 2.5, 3.5):
        after = t >= tr
        e[after] += 5e-6 * np.exp(-(t[after] - tr) / 0.02)  # 5 µm peak, τ = 20 ms
    f = metrics.reversal_figures(t, e, v)
    assert f["reversal_peak_um"] == pytest.approx(5.0, rel=1e-3)
    assert f["reversal_decay_s"] == pytest.approx(0.02 * math.log(10), abs=2e-3)  # to 10 % of the peak
    assert f["reversals"] == 3  # the last has no full window


def test_amplitude_ratio_and_bad_input():
    t = np.linspace(0.0, 2.0, 2001)
    xr = np.sin(2 * math.pi * t)
    assert metrics.amplitude_ratio(t, 0.9 * np.sin(2 * math.pi * t - 0.3), xr, 1.0) == pytest.approx(0.9)
    with pytest.raises(ValueError, match="finite"):
        metrics.summarize(t, np.full_like(t, np.nan), t)
    with pytest.raises(ValueError, match="length"):
        metrics.chatter(t, t[:-1])
