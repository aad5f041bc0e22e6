"""ControllerConfig validation and the §6 presets."""

import math
from pathlib import Path

import pytest
import yaml

from ballscrew_ros.control import CONTROLLERS, ControllerConfig, make_controller, switch_controller
from ballscrew_ros.loop.trajectory import ReferenceSample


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


def test_auto_friction_estimate_is_feedforward_except_for_smc_below_2khz():
    cfg = ControllerConfig()
    assert cfg.friction_estimate == "auto" and cfg.dt == 1e-3
    assert {law: make_controller(law).friction_mode for law in CONTROLLERS} == {
        "smc": "none",
        "csmc": "feedforward",
        "fsmc": "feedforward",
    }
    for dt in (5e-4, 1e-5):  # 2 kHz and 100 kHz: the chapter's −f̂ for every law
        assert {cfg.replace(dt=dt).friction_estimate_for(law) for law in CONTROLLERS} == {"feedforward"}
    assert cfg.replace(dt=1 / 1999.0).friction_estimate_for("smc") == "none"
    for est in ("none", "feedforward", "observer"):  # an explicit choice applies to every law
        assert {make_controller(law, cfg.replace(friction_estimate=est)).friction_mode for law in CONTROLLERS} == {
            est
        }
    with pytest.raises(ValueError, match="unknown controller"):
        cfg.friction_estimate_for("pid")


def test_the_node_yaml_mirrors_the_config_defaults():
    """config/controller.yaml repeats ControllerConfig's defaults (the node declares them from it)."""
    path = Path(__file__).resolve().parents[1] / "config" / "controller.yaml"
    params = yaml.safe_load(path.read_text())["/**/controller"]["ros__parameters"]
    cfg = ControllerConfig()
    for name in ("reading", "friction_estimate", "sampling_aware", "fuzzy_s_scale", "fuzzy_sc_scale"):
        assert params[name] == getattr(cfg, name), name
    assert (params["fuzzy_out_scale"], params["nominal"], params["bound"]) == (20.0, "nominal", "bound")
    assert (cfg.fuzzy_s_scale, cfg.fuzzy_sc_scale, cfg.fuzzy_out_scale) == (4.0, 4.0, 20.0)


def test_switch_from_smc_hands_over_the_running_friction_copy():
    """SMC runs f̂ = none under auto but keeps ẑ on θ̇_r, so FSMC (feedforward) takes over the built-up ẑ."""
    ref = ReferenceSample(0.3, 2.0, 0.0)
    smc = make_controller("smc")
    for k in range(20):
        assert smc.compute(k * 1e-3, 0.3, 2.0, ref).u_eq == pytest.approx(0.0, abs=1e-12)  # e = 0, α_r = 0, no f̂
    assert smc.z_hat == pytest.approx(6.24 / 2e5, rel=1e-9)  # sgn(v)·ĝ(v)
    fsmc = switch_controller(smc, "fsmc")
    assert fsmc.friction_mode == "feedforward" and fsmc.z_hat == smc.z_hat
    assert fsmc.compute(0.02, 0.3, 2.0, ref).u_eq == pytest.approx(6.24 + 1.2 * 2.0, rel=1e-9)  # steady F̂(v)
