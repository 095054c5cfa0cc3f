"""Argument checks: the value comes back in working form, or the error names the argument."""

from __future__ import annotations

import numpy as np
import pytest

from mj_manipulator.core import validation as check


def test_integer_and_seed():
    assert check.integer(np.int64(3), "n", minimum=0) == 3
    with pytest.raises(TypeError, match="n must be an integer"):
        check.integer(1.5, "n")
    with pytest.raises(TypeError, match="n must be an integer"):
        check.integer(True, "n")
    with pytest.raises(ValueError, match="n must be >= 0"):
        check.integer(-1, "n", minimum=0)
    rng = np.random.default_rng(0)
    assert check.seed(rng) is rng and check.seed(None) is None and check.seed(7) == 7
    with pytest.raises(TypeError, match=r"rng must be None, an int >= 0 or a numpy"):
        check.seed("seed", "rng")
    with pytest.raises(ValueError, match="rng must be >= 0"):
        check.seed(-1, "rng")


def test_real_array_shapes():
    arr = np.zeros((3, 2))
    assert check.real_array(arr, "a", shape=(3, 2)) is arr  # no copy for float64 arrays
    assert check.real_array(arr, "a", shape=(-1, 2)).shape == (3, 2)
    with pytest.raises(ValueError, match=r"a must have shape \(N, 3\), got \(3, 2\)"):
        check.real_array(arr, "a", shape=(-1, 3))
    with pytest.raises(ValueError, match=r"q must have shape \(7,\)"):
        check.vector(np.zeros(6), "q", 7)
    with pytest.raises(ValueError, match="q contains NaN"):
        check.vector([0.0, np.nan], "q")
    with pytest.raises(TypeError, match="q must be real"):
        check.vector(np.array([1j]), "q")


def test_complex_elements_are_refused_without_a_cast_warning():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a ComplexWarning would mean a silent cast
        with pytest.raises(TypeError, match="q must be real"):
            check.real_array(np.array([1.0, np.complex128(2 + 1j)], dtype=object), "q")
        with pytest.raises(TypeError, match="q must be a numeric array"):
            check.real_array([np.array([1 + 1j]), 2.0], "q")
        assert check.real_array(np.array([1, 2], dtype=object), "q").dtype == np.float64


def test_positive_vector():
    np.testing.assert_array_equal(check.positive_vector([0.1, 0.2], "half", 2), [0.1, 0.2])
    with pytest.raises(ValueError, match=r"half must hold numbers > 0, got \[0.1, 0.0\]"):
        check.positive_vector([0.1, 0.0], "half", 2)
    with pytest.raises(ValueError, match=r"half must have shape \(3,\)"):
        check.positive_vector([0.1, 0.2], "half", 3)


def test_scalars():
    assert check.positive(2, "x") == 2.0
    assert check.non_negative(0, "x") == 0.0
    assert check.in_range(0.5, "f", 0.0, 1.0) == 0.5
    with pytest.raises(ValueError, match=r"f must be in \[0.0, 1.0\]"):
        check.in_range(1.5, "f", 0.0, 1.0)
    with pytest.raises(TypeError, match="x must be a real number"):
        check.positive("1", "x")
    with pytest.raises(ValueError, match="x must be finite"):
        check.non_negative(float("inf"), "x")


def test_twists_are_bounded_so_they_can_be_squared():
    assert check.twist([0.1, 0, 0, 0, 0, 1e6]).shape == (6,)
    with pytest.raises(ValueError, match="twist has a component of magnitude 1e\\+200"):
        check.twist([1e200, 0, 0, 0, 0, 0])
