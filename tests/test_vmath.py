"""The kernels' vectorisable elementary functions (rover_gym._vmath) against numpy's
(the C library's): an independent implementation of the same functions."""

import numpy as np
import pytest
from numba import njit

from rover_gym import _vmath

TOL = 2 * np.finfo(float).eps  # 4.4e-16, relative (absolute for sin, cos): the kernels need 1e-9


def _vectorised(fn):
    @njit(error_model="numpy")  # as the kernels: no zero-division checks
    def apply(x, out):
        for i in range(x.size):
            out[i] = fn(x[i])

    def call(x):
        out = np.empty_like(x)
        apply(x, out)
        return out

    return call


FUNCTIONS = {
    "atan": (_vmath.atan, np.arctan, 1e4),
    "exp": (_vmath.exp, np.exp, 700.0),
    "expm1": (_vmath.expm1, np.expm1, 700.0),
    "tanh": (_vmath.tanh, np.tanh, 30.0),
}


def _grid(limit):
    """Dense uniform, logarithmic (tiny to large magnitudes) and branch-edge samples."""
    rng = np.random.default_rng(0)
    uniform = rng.uniform(-limit, limit, 200_000)
    mags = np.logspace(-300, np.log10(limit), 20_000)
    edges = np.array([0.5, 0.625, 0.66, 2.41421356237309504880, 1.0])
    edges = np.concatenate([edges, np.nextafter(edges, 0), np.nextafter(edges, 10)])
    x = np.concatenate([uniform, mags, edges, [0.0]])
    return np.concatenate([x, -x])


@pytest.mark.parametrize("name", FUNCTIONS)
def test_within_two_epsilons_of_numpy(name):
    fn, ref, limit = FUNCTIONS[name]
    x = _grid(limit)
    with np.errstate(over="ignore"):
        got, want = _vectorised(fn)(x), ref(x)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.abs(got - want) / np.abs(want)
    rel[want == 0] = np.abs(got[want == 0])
    assert np.max(rel) <= TOL, x[np.argmax(rel)]


@pytest.mark.parametrize("name", FUNCTIONS)
def test_special_values_as_numpy(name):
    fn, ref, _ = FUNCTIONS[name]
    x = np.array([np.nan, np.inf, -np.inf, 0.0, -0.0, 1e308, -1e308, 5e-324, -5e-324])
    with np.errstate(over="ignore", invalid="ignore"):
        got, want = _vectorised(fn)(x), ref(x)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(np.signbit(got), np.signbit(want))


def test_exp_flushes_subnormal_results_and_overflows_like_numpy():
    # above ln(max float) the result is inf as numpy's; where numpy's result is subnormal
    # (below 2.2e-308, x < ln(2^-1022) = -708.396) this exp returns 0 by design (subnormal
    # arithmetic is ~100x slower); just above that edge, results are normal and accurate
    x = np.array([709.79, 709.9, 800.0])
    with np.errstate(over="ignore"):
        np.testing.assert_array_equal(_vectorised(_vmath.exp)(x), np.exp(x))
    sub = np.concatenate([np.linspace(-800.0, -708.4, 500), [-np.inf]])
    np.testing.assert_array_equal(_vectorised(_vmath.exp)(sub), 0.0)
    edge = np.linspace(-708.39, -700.0, 500)
    got, want = _vectorised(_vmath.exp)(edge), np.exp(edge)
    assert np.all(want >= np.finfo(float).tiny)
    assert np.max(np.abs(got - want) / want) <= TOL


def _sincos(x):
    @njit(error_model="numpy")
    def apply(x, s, c):
        for i in range(x.size):
            s[i], c[i] = _vmath.sincos(x[i])

    s, c = np.empty_like(x), np.empty_like(x)
    apply(x, s, c)
    return s, c


def test_sincos_within_two_epsilons_of_numpy():
    # absolute error: sin and cos are bounded by 1, and near their zeros any argument
    # reduction leaves an absolute, not a relative, error; headings stay far below 1e4 rad
    rng = np.random.default_rng(1)
    x = np.concatenate(
        [rng.uniform(-10, 10, 200_000), rng.uniform(-1e4, 1e4, 200_000), np.logspace(-300, 4, 5000)]
    )
    x = np.concatenate([x, -x, np.arange(-64, 65) * (np.pi / 4)])
    s, c = _sincos(x)
    assert np.max(np.abs(s - np.sin(x))) <= TOL
    assert np.max(np.abs(c - np.cos(x))) <= TOL
    # the small-angle identities, exact in double
    tiny = np.array([1e-300, -1e-300, 1e-20, 0.0, -0.0])
    s, c = _sincos(tiny)
    np.testing.assert_array_equal(s, tiny)
    np.testing.assert_array_equal(np.signbit(s), np.signbit(tiny))
    np.testing.assert_array_equal(c, 1.0)


def test_sincos_of_inf_and_nan_is_nan():
    s, c = _sincos(np.array([np.inf, -np.inf, np.nan]))
    assert np.isnan(s).all() and np.isnan(c).all()
