"""Table 1 and Table 2 presets and their validation."""

import math

import pytest

from ballscrew_ros.physics import BOUND, MECHANICS, NOMINAL, TRUE, FrictionParams, get_preset

pytestmark = pytest.mark.numeric


def test_effective_inertia_table_1():
    assert MECHANICS.J == pytest.approx(2.12e-4 + 62.4 * 1.5923e-3**2)
    assert MECHANICS.J == pytest.approx(3.702e-4, rel=1e-3)


def test_table_2_presets():
    assert TRUE.sigma0 == 1e5 and TRUE.sigma1 == pytest.approx(math.sqrt(1e5)) and TRUE.vs == 1e-3
    assert NOMINAL.sigma0 == 2e5 and NOMINAL.sigma2 == 1.2 and NOMINAL.vs == 5e-3
    assert BOUND.sigma2 == 1.0 and BOUND.Fs == 9.36
    assert get_preset("nominal") is NOMINAL


def test_invalid_parameters_are_rejected_with_reason():
    with pytest.raises(ValueError, match="unknown friction preset"):
        get_preset("wet")
    with pytest.raises(ValueError, match="sigma0"):
        TRUE.replace(sigma0=-1.0)
    with pytest.raises(ValueError, match="Fs"):
        FrictionParams(1e5, 300, 0.4, Fc=9.0, Fs=6.0, vs=1e-3)
    with pytest.raises(ValueError, match="finite"):
        TRUE.replace(Fc=float("nan"))
