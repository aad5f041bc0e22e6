"""ControllerConfig validation and the §6 presets."""

import math

import pytest

from ballscrew_ros.control import CONTROLLERS, ControllerConfig, make_controller


def test_chapter_gains():
    smc = ControllerConfig.for_controller("smc")
    csmc = ControllerConfig.for_controller("csmc")
    fsmc = ControllerConfig.for_controller("fsmc")
    assert (smc.lam, smc.eta, smc.phi) == (150.0, 120.0, 0.1)
    assert (csmc.lam, csmc.eta, csmc.phi) == (150.0, 20.0, 0.1)
    assert fsmc.lam == 150.0
    assert ControllerConfig.for_controller("smc", lam=100.0).lam == 100.0


@pytest.mark.parametrize(
    ("changes", "reason"),
    [
        ({"lam": 0.0}, "lam"),
        ({"lam": -1.0}, "lam"),
        ({"phi": 0.0}, "phi"),
        ({"eta": -1.0}, "eta"),
        ({"lam": math.nan}, "NaN"),
        ({"phi": math.inf}, "phi"),
        ({"dt": 0.0}, "dt"),
        ({"max_torque": 0.0}, "max_torque"),
        ({"reading": "loose"}, "reading"),
        ({"friction_estimate": "magic"}, "friction_estimate"),
        ({"nominal": "hat"}, "nominal"),
        ({"sampling_aware": 1}, "sampling_aware"),
        ({"lam": "150"}, "lam"),
        ({"fuzzy_output_mf": ((0, 0, 0),) * 5}, "fuzzy_output_mf"),
        ({"fuzzy_input_mf": ((-1, -1, 0), (-1, 0, 0.5), (0, 0.5, 0.5))}, "cover"),
        ({"no_such": 1}, "unknown"),
    ],
)
def test_bad_values_are_rejected_with_the_reason(changes, reason):
    with pytest.raises(ValueError, match=reason):
        ControllerConfig().replace(**changes)


def test_unknown_controller():
    with pytest.raises(ValueError, match="unknown controller"):
        ControllerConfig.for_controller("pid")
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("pid")


def test_as_dict_round_trips():
    cfg = ControllerConfig.for_controller("csmc", reading="literal", max_torque=50.0)
    assert ControllerConfig(**cfg.as_dict()) == cfg
    assert set(CONTROLLERS) == {"smc", "csmc", "fsmc"}
