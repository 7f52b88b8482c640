"""Impedance gains validation."""

import numpy as np
import pytest

from controllers import GAIN_BOUNDS, ImpedanceGains, InvalidParameterError, validate_gain_batch


def test_valid_gains():
    g = ImpedanceGains(25, 3, 0)
    np.testing.assert_array_equal(g.as_array(), [25.0, 3.0, 0.0])
    assert ImpedanceGains.from_array([1, 2, 3]) == ImpedanceGains(1.0, 2.0, 3.0)
    assert GAIN_BOUNDS == ((0.0, 30.0), (0.0, 5.0), (0.0, 5.0))


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((-1, 3, 0), "k"),
        ((25, float("nan"), 0), "b"),
        ((25, 3, float("inf")), "i"),
        (("x", 3, 0), "k"),
    ],
)
def test_bad_gain_names_it(args, name):
    with pytest.raises(InvalidParameterError, match=rf"^{name}="):
        ImpedanceGains(*args)


def test_batch_validation():
    np.testing.assert_array_equal(validate_gain_batch([[1, 2, 3]]).shape, (1, 3))
    with pytest.raises(ValueError, match="shape"):
        validate_gain_batch(np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"gains\[1\]\.b"):
        validate_gain_batch([[1, 1, 1], [1, -1, 1]])
    with pytest.raises(ValueError, match=r"gains\[0\]\.i"):
        validate_gain_batch([[1, 1, np.nan]])
