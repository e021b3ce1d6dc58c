"""The 'benchmarks with known answers' of EQUATIONS.md, recomputed independently.

- beta_n L: roots of cos(x) cosh(x) = -1 (cantilever) and = +1 (clamped-clamped, free-free).
- Mattiasson (1981) tip values of the inextensible elastica cantilever under a tip load of fixed
  direction, k = P L^2 / (E I): theta'' = -k cos(theta) on s in [0, 1], theta(0) = 0,
  theta'(1) = 0 (shooting on theta'(0)); x' = cos(theta), y' = sin(theta);
  tip u/L = 1 - x(1), v/L = y(1), rotation theta(1).
"""
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

CANTILEVER = [1.87510407, 4.69409113, 7.85475744, 10.99554073]
CLAMPED = [4.73004074, 7.85320462, 10.99560784, 14.13716549]
MATTIASSON = {1: (0.05643, 0.30172, 0.46135), 2: (0.16064, 0.49346, 0.78175),
              5: (0.38763, 0.71379, 1.21537), 10: (0.55500, 0.81061, 1.43029)}


def roots(sign):
    f = lambda x: np.cos(x) * np.cosh(x) - sign  # noqa: E731
    xs = np.linspace(0.5, 15, 3000)
    out = []
    for a, b in zip(xs[:-1], xs[1:]):
        if f(a) * f(b) < 0:
            out.append(brentq(f, a, b, xtol=1e-14))
    return out[:4]


def test_beta_n_L():
    assert np.allclose(roots(-1), CANTILEVER, atol=1e-8)
    assert np.allclose(roots(+1), CLAMPED, atol=1e-8)


def elastica_tip(k):
    def rhs(s, y):
        th, dth, x, yy = y
        return [dth, -k * np.cos(th), np.cos(th), np.sin(th)]

    def end(c):
        sol = solve_ivp(rhs, (0, 1), [0.0, c, 0.0, 0.0], rtol=1e-12, atol=1e-13)
        return sol.y[:, -1]

    c = brentq(lambda c: end(c)[1], 0.0, k, xtol=1e-14)  # theta'(0) = k cos(...) integral <= k
    th, _, x, y = end(c)
    return 1 - x, y, th


@pytest.mark.parametrize("k", sorted(MATTIASSON))
def test_mattiasson_elastica(k):
    got = elastica_tip(k)
    assert np.allclose(got, MATTIASSON[k], atol=6e-6), got
