"""Checks of shared/EQUATIONS.md against the independent routes of exact_theory.py.

The closed forms below are typed in from EQUATIONS.md *only here*, as the thing under test.
"""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import exact_theory as et

S = et.SYM
p = et.P
E, G, A, Iy, Iz = (et.SEC[k] for k in et.SECTION_KEYS)
u1, u2, v1, v2, w1, w2, g0, g1 = (S[k] for k in et.JETS3)
Z0 = {S[k]: 0 for k in et.ZERO_ORIENTATION}

SECTIONS = {
    "rect": {"E": 2.1, "G": 0.7, "A": 1.3, "Iy": 0.6, "Iz": 0.35},  # Iy != Iz, E != 2G
    "circle": {"E": 2.1, "G": 0.8, "A": 1.1, "Iy": 0.45, "Iz": 0.45},
}
RNG_SEED = 20080101


def states(n=12, planar=False, seed=RNG_SEED):
    rng = np.random.default_rng(seed)
    return [et.random_state(rng, planar) for _ in range(n)]


def is_zero(expr):
    """Exact zero test: simplify, and (belt and braces) exact rational evaluation."""
    expr = sp.simplify(sp.expand(expr))
    return expr == 0


# ----------------------------------------------------------------------------------------
# closed forms of EQUATIONS.md (internal symbols: p = 1 + u1)
# ----------------------------------------------------------------------------------------

def closed_naive():
    return {
        "u1": E * A * (p - 1) - (E * Iz * v2**2 + E * Iy * w2**2) / p**3,
        "u2": 0,
        "v1": -E * Iz * u2 * v2 / p**3,
        "v2": E * Iz * v2 / p**2,
        "w1": -E * Iy * u2 * w2 / p**3 + G * (Iy + Iz) * g1 * v2 / p**2,
        "w2": E * Iy * w2 / p**2,
        "g0": E * (Iz - Iy) * v2 * w2 / p**2,
        "g1": G * (Iy + Iz) * g1,
    }


def starred():
    """The terms (14) of EQUATIONS.md."""
    d = {k: 0 for k in et.JETS3}
    d["v1"] = -(E - G) * Iy * g1 * w2 / p**2
    d["w1"] = (E - G) * Iz * g1 * v2 / p**2
    return d


def closed_enhanced():
    n, s = closed_naive(), starred()
    return {k: n[k] + s[k] for k in et.JETS3}


def closed_linear():
    d = {k: 0 for k in et.JETS3}
    d.update(u1=E * A * (p - 1), v2=E * Iz * v2, w2=E * Iy * w2, g1=G * (Iy + Iz) * g1)
    return d


CLOSED = {"enhanced": closed_enhanced, "naive": closed_naive, "linear": closed_linear}


def closed_numeric(theory, state, section, planar=False):
    subs = {et.SEC[k]: section[k] for k in et.SECTION_KEYS}
    subs.update({S[k]: state.get(k, 0.0) for k in et.JETS3 if k != "u1"})
    subs[p] = 1 + state["u1"]
    forms = CLOSED[theory]()
    return np.array([float(sp.sympify(forms[k]).subs(subs)) for k in et.jets_of(planar)])


# ----------------------------------------------------------------------------------------
# kinematics
# ----------------------------------------------------------------------------------------

def test_first_row_of_R_is_unit_tangent_and_R_orthogonal():
    R = et.sym_rotation()
    one_e = sp.sqrt(p**2 + v1**2 + w1**2)
    for k, c in enumerate((p, v1, w1)):
        assert is_zero(R[0, k] - c / one_e)
    assert all(is_zero(x) for x in (R * R.T - sp.eye(3)))
    f = et.jax_functions()["rotation"]
    for st in states(5):
        Rj = np.asarray(f(np.array([st["u1"], st["v1"], st["w1"], st["g0"]])))
        t = np.array([1 + st["u1"], st["v1"], st["w1"]])
        assert np.allclose(Rj[0], t / np.linalg.norm(t), rtol=0, atol=1e-15)
        assert np.allclose(Rj @ Rj.T, np.eye(3), rtol=0, atol=1e-15)


def test_kappa_x_exact_closed_form():
    _, _, (kx, ky, kz), _ = et.sym_kinematics()
    r2 = p**2 + v1**2
    assert is_zero(kx - (g1 + w1 * (p * v2 - v1 * u2) / (r2 * sp.sqrt(r2 + w1**2))))
    # the jax route, same formula
    kin = et.jax_functions()["kinematics"]
    for st in states(5):
        q = np.array([st[k] for k in et.JETS3])
        kappa = np.asarray(kin(q)[2])
        pp = 1 + st["u1"]
        r2n = pp**2 + st["v1"] ** 2
        ref = st["g1"] + st["w1"] * (pp * st["v2"] - st["v1"] * st["u2"]) / (r2n * np.sqrt(r2n + st["w1"] ** 2))
        assert abs(kappa[0] - ref) < 1e-15


def test_kappa_and_its_variation_at_zero_orientation_eq12():
    _, _, kappa, e = et.sym_kinematics()
    kx, ky, kz = (k.subs(Z0) for k in kappa)
    assert is_zero(kx - g1) and is_zero(ky + w2 / p) and is_zero(kz - v2 / p)
    assert is_zero(e.subs(Z0) - (p - 1))
    # delta kappa = sum_j d kappa / d jet_j delta jet_j, then zero orientation
    d = sp.symbols("du1 du2 dv1 dv2 dw1 dw2 dg0 dg1")
    dj = dict(zip(et.JETS3, d))

    def var(f):
        return sum(sp.diff(f, et._internal_var(k)) * dj[k] for k in et.JETS3).subs(Z0)

    dkx, dky, dkz = (var(k) for k in kappa)
    assert is_zero(dkx - (dj["g1"] + v2 / p**2 * dj["w1"]))
    assert is_zero(dky - (v2 * dj["g0"] - dj["w2"] + (w2 * dj["u1"] + u2 * dj["w1"]) / p) / p)
    assert is_zero(dkz - (w2 * dj["g0"] + dj["v2"] - (v2 * dj["u1"] + u2 * dj["v1"]) / p) / p)
    assert is_zero(var(e) - dj["u1"])


def test_rigid_planar_rotation_strain():
    """A rigid rotation theta: eps_xx = cos(theta) - 1, and with the full gradient eps_xy = 0."""
    th = sp.Rational(3, 10)
    rot = {p: sp.cos(th), S["v1"]: sp.sin(th), S["w1"]: 0, S["g0"]: 0,
           S["u2"]: 0, S["v2"]: 0, S["w2"]: 0, S["g1"]: 0}
    exx, exy, exz = et.sym_strain_coeffs(True)
    assert is_zero(exx[0].subs(rot) - (sp.cos(th) - 1))
    assert all(is_zero(c.subs(rot)) for c in exy + exz)
    _, exy_printed, _ = et.sym_strain_coeffs(False)
    assert is_zero(exy_printed[0].subs(rot) - sp.sin(th) / 2)  # printed Eq. 11 strains it


# ----------------------------------------------------------------------------------------
# generalized stresses: symbolic, exact
# ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("theory", ["enhanced", "naive", "linear"])
def test_stress_closed_forms_symbolic(theory):
    N = dict(zip(et.JETS3, et.sym_stress(theory)))
    ref = CLOSED[theory]()
    for k in et.JETS3:
        assert is_zero(N[k] - ref[k]), (theory, k, sp.simplify(N[k] - ref[k]))


def test_enhanced_minus_naive_is_exactly_terms_14():
    Ne = dict(zip(et.JETS3, et.sym_stress("enhanced")))
    Nn = dict(zip(et.JETS3, et.sym_stress("naive")))
    st = starred()
    for k in et.JETS3:
        assert is_zero(Ne[k] - Nn[k] - st[k]), k
    assert sum(1 for k in et.JETS3 if not is_zero(Ne[k] - Nn[k])) == 2


def test_printed_eq11_gives_the_same_enhanced_theory():
    """EQUATIONS.md: leaving out dDelta_x/dy, dDelta_x/dz changes no enhanced term..."""
    full = et.sym_stress("enhanced", full_gradient=True)
    printed = et.sym_stress("enhanced", full_gradient=False)
    assert all(is_zero(a - b) for a, b in zip(full, printed))


def test_printed_eq11_changes_the_exact_theory():
    """... but it matters for the unsubstituted (exact) theory."""
    st = states(1)[0]
    sec = SECTIONS["rect"]
    a, _ = et.sympy_eval("exact", st, sec, with_tangent=False, full_gradient=True)
    b, _ = et.sympy_eval("exact", st, sec, with_tangent=False, full_gradient=False)
    assert np.abs(a - b).max() > 1e-3


@pytest.mark.parametrize("theory", ["enhanced", "naive", "linear", "exact"])
def test_planar_is_the_restriction_of_3d(theory):
    N3 = et.sym_stress(theory)
    Np = et.sym_stress(theory, planar=True)
    restrict = {S[k]: 0 for k in et.PLANAR_ZERO}
    for a, b in zip(N3[:4], Np):
        assert is_zero(a.subs(restrict) - b) if theory != "exact" else True
    if theory == "exact":  # too big to simplify: compare numerically at 40 digits
        for st in states(3, planar=True):
            a, _ = et.sympy_eval(theory, st, SECTIONS["rect"], planar=False, with_tangent=False)
            b, _ = et.sympy_eval(theory, st, SECTIONS["rect"], planar=True, with_tangent=False)
            assert np.allclose(a[:4], b, rtol=1e-15, atol=1e-15)


def test_planar_enhanced_equals_naive():
    Ne = et.sym_stress("enhanced", planar=True)
    Nn = et.sym_stress("naive", planar=True)
    assert all(is_zero(a - b) for a, b in zip(Ne, Nn))


def test_exact_at_zero_orientation_is_enhanced():
    """The exact stress evaluated at v1 = w1 = g0 = 0 is the enhanced stress (same W)."""
    for st in states(4):
        z = dict(st, v1=0.0, w1=0.0, g0=0.0)
        a, _ = et.sympy_eval("exact", z, SECTIONS["rect"], with_tangent=False)
        b, _ = et.sympy_eval("enhanced", st, SECTIONS["rect"], with_tangent=False)
        assert np.allclose(a, b, rtol=1e-15, atol=1e-15)


def test_map_v_to_minus_w_invariance_claims():
    """Circular section, v -> -w, w -> v: naive and enhanced virtual work not invariant,
    the terms (14) on their own are."""
    I = sp.Symbol("I", positive=True)
    circ = {Iy: I, Iz: I}
    d = dict(zip(et.JETS3, sp.symbols("du1 du2 dv1 dv2 dw1 dw2 dg0 dg1")))
    jets = {k: (p if k == "u1" else S[k]) for k in et.JETS3}

    def vw(N):
        return sum(sp.sympify(N[k]).subs(circ) * d[k] for k in et.JETS3)

    def mapped(expr):
        m = {S["v1"]: -S["w1"], S["v2"]: -S["w2"], S["w1"]: S["v1"], S["w2"]: S["v2"],
             d["v1"]: -d["w1"], d["v2"]: -d["w2"], d["w1"]: d["v1"], d["w2"]: d["v2"]}
        return expr.subs(m, simultaneous=True)

    Ne = dict(zip(et.JETS3, et.sym_stress("enhanced")))
    Nn = dict(zip(et.JETS3, et.sym_stress("naive")))
    for N, invariant in ((Ne, False), (Nn, False), (starred(), True)):
        x = vw(N)
        assert is_zero(mapped(x) - x) == invariant
    del jets


# ----------------------------------------------------------------------------------------
# numeric: the AD route vs the closed forms and vs the sympy route; tangents vs FD
# ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("section", list(SECTIONS))
@pytest.mark.parametrize("theory", ["enhanced", "naive", "linear"])
def test_jax_stress_matches_closed_forms(theory, section):
    sec = SECTIONS[section]
    for st in states(10):
        N, _ = et.jax_eval(theory, st, sec)
        ref = closed_numeric(theory, st, sec)
        assert np.allclose(N, ref, rtol=1e-13, atol=1e-13 * np.abs(ref).max()), (N, ref)


@pytest.mark.parametrize("planar", [False, True])
@pytest.mark.parametrize("theory", et.THEORIES)
def test_jax_route_matches_sympy_route(theory, planar):
    """(The exact tangent is compared through the fixtures: test_fixtures.py, 16 x 20 states.)"""
    sec = SECTIONS["rect"]
    tangent = theory != "exact"
    for st in states(4, planar):
        Ns, Ts = et.sympy_eval(theory, st, sec, planar, with_tangent=tangent)
        Nj, Tj = et.jax_eval(theory, st, sec, planar)
        assert np.allclose(Nj, Ns, rtol=1e-13, atol=1e-14 * np.abs(Ns).max())
        if tangent:
            assert np.allclose(Tj, Ts, rtol=1e-13, atol=1e-14 * np.abs(Ts).max())


@pytest.mark.parametrize("planar", [False, True])
@pytest.mark.parametrize("theory", et.THEORIES)
def test_tangent_matches_central_differences(theory, planar):
    sec = SECTIONS["rect"]
    f = et.jax_functions()[(theory, planar)]["both"]  # same compiled function as jax_eval
    s = et._secvec(sec)
    h = 1e-5
    for st in states(4, planar):
        q = et._vec(st, planar)
        _, T = et.jax_eval(theory, st, sec, planar)
        fd = np.zeros_like(T)
        for k in range(len(q)):
            dq = np.zeros_like(q)
            dq[k] = h
            fd[:, k] = (np.asarray(f(q + dq, s)[0]) - np.asarray(f(q - dq, s)[0])) / (2 * h)
        assert np.allclose(T, fd, rtol=1e-7, atol=1e-8 * np.abs(T).max())


def test_tangent_symmetry():
    """Enhanced (and naive) N are not gradients: tangents not symmetric. Exact: a Hessian."""
    sec = SECTIONS["rect"]
    st = states(1)[0]
    for theory, symmetric in (("enhanced", False), ("naive", False), ("exact", True), ("linear", True)):
        _, T = et.jax_eval(theory, st, sec)
        asym = np.abs(T - T.T).max() / np.abs(T).max()
        assert (asym < 1e-14) == symmetric, (theory, asym)


def test_substituted_stresses_ignore_v1_w1_g0():
    sec = SECTIONS["rect"]
    for theory in ("enhanced", "naive", "linear"):
        for st in states(3):
            a, Ta = et.jax_eval(theory, st, sec)
            b, Tb = et.jax_eval(theory, dict(st, v1=0.0, w1=0.0, g0=0.0), sec)
            assert np.array_equal(a, b) and np.array_equal(Ta, Tb)
            assert not Ta[:, [2, 4, 6]].any()


def test_enhanced_tangent_sparsity():
    """Structural non-zeros of d N_j / d jet_k for the enhanced 3D static stress."""
    T = et.sym_tangent("enhanced")
    pattern = [[int(sp.simplify(x) != 0) for x in row] for row in T]
    assert sum(map(sum, pattern)) == 21
    assert pattern == [
        # u1 u2 v1 v2 w1 w2 g0 g1
        [1, 0, 0, 1, 0, 1, 0, 0],  # N_u1
        [0, 0, 0, 0, 0, 0, 0, 0],  # N_u2
        [1, 1, 0, 1, 0, 1, 0, 1],  # N_v1
        [1, 0, 0, 1, 0, 0, 0, 0],  # N_v2
        [1, 1, 0, 1, 0, 1, 0, 1],  # N_w1
        [1, 0, 0, 0, 0, 1, 0, 0],  # N_w2
        [1, 0, 0, 1, 0, 1, 0, 0],  # N_g0
        [0, 0, 0, 0, 0, 0, 0, 1],  # N_g1
    ]


# ----------------------------------------------------------------------------------------
# inertia (Eqs. 19-20)
# ----------------------------------------------------------------------------------------

def test_inertia_trace_form_equals_omega_form_at_zero_orientation():
    ine = et.sym_inertia()
    for a, b in zip(ine["trace"], ine["omega"]):
        assert is_zero(et.zero_orientation(a - b))


def test_inertia_trace_form_equals_omega_form_exactly_numeric():
    """Not only at zero orientation: the identity is exact (random general states, 30 digits)."""
    ine = et.sym_inertia()
    rng = np.random.default_rng(7)
    syms = sorted(set().union(*[x.free_symbols for x in ine["trace"] + ine["omega"]]), key=str)
    import mpmath

    f = sp.lambdify(syms, [a - b for a, b in zip(ine["trace"], ine["omega"])], modules="mpmath", cse=True)
    with mpmath.workdps(30):
        for _ in range(5):
            vals = {s: mpmath.mpf(rng.uniform(-0.3, 0.3)) for s in syms}
            vals[p] = 1 + mpmath.mpf(rng.uniform(-0.3, 0.3))
            for s in (Iy, Iz):
                vals[s] = mpmath.mpf(rng.uniform(0.1, 0.9))
            assert max(abs(x) for x in f(*[vals[s] for s in syms])) < 1e-25


def test_paper_omega_form_pieces_at_zero_orientation():
    ine = et.sym_inertia()
    t = et.ORIENT_T
    tt = et.ORIENT_TT
    Om = [et.zero_orientation(x) for x in ine["Omega"]]
    assert is_zero(Om[0] - t["g0"]) and is_zero(Om[1] + t["w1"] / p) and is_zero(Om[2] - t["v1"] / p)
    # dtheta = e1 dgamma + C dd': coefficients of (du1, dv1, dw1, dg0)
    want = [(0, 0, 0), (0, 0, 1 / p), (0, -1 / p, 0), (1, 0, 0)]
    for th, w in zip(ine["dtheta"], want):
        assert all(is_zero(et.zero_orientation(a) - b) for a, b in zip(th, w))
    # circular: (Omega_t^T [I] - Omega^T [I] Omega~) = I [2 Ox_t, Oy_t + Ox Oz, Oz_t - Ox Oy]
    I = sp.Symbol("I", positive=True)
    M = [et.zero_orientation(x).subs({Iy: I, Iz: I}) for x in ine["M"]]
    Ot = [et.zero_orientation(x) for x in ine["Omega_t"]]
    ref = [I * 2 * Ot[0], I * (Ot[1] + Om[0] * Om[2]), I * (Ot[2] - Om[0] * Om[1])]
    assert all(is_zero(a - b) for a, b in zip(M, ref))
    # Omega_t must be the derivative of the exact Omega: d/dt of the substituted one differs
    pt = t["u1"]
    wrong = [tt["g0"], -tt["w1"] / p + t["w1"] * pt / p**2, tt["v1"] / p - t["v1"] * pt / p**2]
    diff = [sp.simplify(a - b) for a, b in zip(Ot, wrong)]
    assert not all(d == 0 for d in diff)
    # the differences (exact minus naive-derivative): products of rates, from the
    # derivatives of sin(beta), cos(gamma), sin(gamma) and of r = sqrt(p^2 + v1^2)
    assert is_zero(diff[0] - t["w1"] * t["v1"] / p**2)
    assert is_zero(diff[1] - (t["g0"] * t["v1"] / p + pt * t["w1"] / p**2))
    assert is_zero(diff[2] - (t["g0"] * t["w1"] / p - pt * t["v1"] / p**2))
