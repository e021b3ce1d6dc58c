"""generated/equations.json read by SymPy: schema, every expression parses, and the stresses of
the zero-orientation theories equal their closed forms typed in here (the paper's Eq. (13) and
the terms (14)), exactly.

This replaces the Rust test `sympy_parses_the_json_and_agrees_on_the_enhanced_stresses` of
derive/tests/beam_report.rs, which skipped whenever the system python3 had no sympy (it never
ran). Here sympy comes from checks/requirements.txt, so under ``run.sh --require`` nothing can
skip. The file is the one `cargo build` writes: tests/it/codegen_fresh.rs asserts that
generated/equations.json is byte-identical to `enbeam_derive::beam::equations_json()`, so
checking the file checks the derivation. ($ENBEAM_EQUATIONS overrides the path, as in
check_cli.py.)

Unlike check_cli.py (the JSON against the independent Python route of exact_theory.py), the
references here are closed forms typed in from the paper: a regression of the derivation and of
the Python route at once would still be caught.
"""
from __future__ import annotations

import json
import os
import pathlib
import random

import pytest
import sympy as sp

ROOT = pathlib.Path(__file__).resolve().parent.parent
EQUATIONS = pathlib.Path(os.environ.get("ENBEAM_EQUATIONS", ROOT / "generated" / "equations.json"))

THEORIES = ("enhanced", "naive", "linear", "exact", "rod")
FIELDS = ("3d", "planar")
SECTIONS = ("stress", "inertia", "gravity", "strong", "strong_formal")
JETS3 = ("u1", "u2", "v1", "v2", "w1", "w2", "g0", "g1")
JETS_PLANAR = ("u1", "u2", "v1", "v2")
NAMES = (
    "u1 u2 u3 u4 v1 v2 v3 v4 w1 w2 w3 w4 g0 g1 g2 E G A Iy Iz rho g "
    "u_tt v_tt w_tt u1_t u1_tt v1_t v1_tt w1_t w1_tt g0_t g0_tt "
    "u2_t u2_tt v2_t v2_tt w2_t w2_tt g1_t g1_tt"
).split()

LOC = {n: sp.Symbol(n) for n in NAMES}
LOC["D"] = sp.Function("D")
LOC["sqrt"] = sp.sqrt
LOC["sin"] = sp.sin
LOC["cos"] = sp.cos
E, G, A, Iy, Iz = (LOC[n] for n in ("E", "G", "A", "Iy", "Iz"))
u1, u2, v1, v2, w1, w2, g0, g1 = (LOC[n] for n in JETS3)
p = 1 + u1


def parse(text):
    return sp.sympify(text, locals=LOC)


@pytest.fixture(scope="module")
def doc():
    # A missing file is a failure, not a skip: `cargo build` writes it.
    assert EQUATIONS.exists(), f"{EQUATIONS} does not exist (run cargo build --release)"
    d = json.loads(EQUATIONS.read_text())
    assert isinstance(d, list) and d, f"{EQUATIONS}: expected a non-empty array"
    return d


def entry(doc, theory, fields):
    hits = [o for o in doc if o["theory"] == theory and o["fields"] == fields]
    assert len(hits) == 1, (theory, fields, len(hits))
    return hits[0]


# closed forms (public symbols: p = 1 + u1 written out)
def closed_naive():
    return {
        "u1": E * A * u1 - (E * Iz * v2**2 + E * Iy * w2**2) / p**3,
        "u2": 0,
        "v1": -E * Iz * u2 * v2 / p**3,
        "v2": E * Iz * v2 / p**2,
        "w1": -E * Iy * u2 * w2 / p**3 + G * (Iy + Iz) * g1 * v2 / p**2,
        "w2": E * Iy * w2 / p**2,
        "g0": E * (Iz - Iy) * v2 * w2 / p**2,
        "g1": G * (Iy + Iz) * g1,
    }


def terms_14():
    """The enhanced theory's new terms (14): enhanced = naive + these."""
    d = {k: 0 for k in JETS3}
    d["v1"] = -(E - G) * Iy * g1 * w2 / p**2
    d["w1"] = (E - G) * Iz * g1 * v2 / p**2
    return d


def closed(theory):
    if theory == "linear":
        d = {k: 0 for k in JETS3}
        d.update(u1=E * A * u1, v2=E * Iz * v2, w2=E * Iy * w2, g1=G * (Iy + Iz) * g1)
        return d
    n = closed_naive()
    if theory == "naive":
        return n
    s = terms_14()
    return {k: n[k] + s[k] for k in JETS3}


def test_schema_every_theory_and_field_set_once(doc):
    assert len(doc) == len(THEORIES) * len(FIELDS)
    for t in THEORIES:
        for f in FIELDS:
            o = entry(doc, t, f)
            assert set(o) == {"theory", "fields", *SECTIONS}, sorted(o)
            jets = JETS3 if f == "3d" else JETS_PLANAR
            assert tuple(o["stress"]) == jets, (t, f, list(o["stress"]))
            # the strong form is omitted (deliberately, too large) for exact / rod in 3D only
            assert (o["strong"] == {}) == (t in ("exact", "rod") and f == "3d"), (t, f)
            assert o["inertia"], (t, f)


def test_every_expression_parses_with_only_known_symbols(doc):
    known = set(LOC.values())
    for o in doc:
        for sec in SECTIONS:
            for k, v in o[sec].items():
                if len(v) > 20000:
                    # exact / rod 3d stresses (up to ~85k characters): sympify takes minutes;
                    # the ones used below are parsed there, the rest by check_cli.py's sampling
                    continue
                e = parse(v)
                stray = {s for s in e.free_symbols if s not in known}
                assert not stray, (o["theory"], o["fields"], sec, k, stray)


@pytest.mark.parametrize("theory", ["enhanced", "naive", "linear"])
@pytest.mark.parametrize("fields", FIELDS)
def test_zero_orientation_stresses_equal_the_closed_forms_exactly(doc, theory, fields):
    o = entry(doc, theory, fields)
    ref = closed(theory)
    planar_zero = {w1: 0, w2: 0, g0: 0, g1: 0}
    for k, text in o["stress"].items():
        want = ref[k] if fields == "3d" else sp.sympify(ref[k]).subs(planar_zero)
        diff = sp.simplify(parse(text) - want)
        assert diff == 0, (theory, fields, k, diff)


def test_enhanced_minus_naive_is_exactly_terms_14_and_planar_equal(doc):
    en = entry(doc, "enhanced", "3d")["stress"]
    na = entry(doc, "naive", "3d")["stress"]
    st = terms_14()
    changed = 0
    for k in JETS3:
        d = sp.simplify(parse(en[k]) - parse(na[k]))
        assert sp.simplify(d - st[k]) == 0, (k, d)
        changed += d != 0
    assert changed == 2  # only N_v' and N_w' gain terms
    enp = entry(doc, "enhanced", "planar")["stress"]
    nap = entry(doc, "naive", "planar")["stress"]
    for k in JETS_PLANAR:
        assert sp.simplify(parse(enp[k]) - parse(nap[k])) == 0, k


def test_exact_at_zero_orientation_is_enhanced_at_random_points(doc):
    """The exact theory's stresses at v1 = w1 = g0 = 0 are the enhanced ones (the same energy,
    substituted after the variation). Evaluated at 5 random points in 30-digit arithmetic;
    the relative tolerance 1e-20 is 10 orders above the 30-digit rounding of expressions of
    ~1e4 operations and far below any wrong term (O(1) relative with these O(1) inputs)."""
    ex = entry(doc, "exact", "3d")["stress"]
    en = entry(doc, "enhanced", "3d")["stress"]
    import mpmath

    rng = random.Random(20080101)
    names = ("E", "G", "A", "Iy", "Iz", "u1", "u2", "v1", "v2", "w1", "w2", "g0", "g1")
    args = [LOC[n] for n in names]
    exact = [sp.lambdify(args, parse(ex[k]), "mpmath") for k in JETS3]
    enh = [sp.lambdify(args, parse(en[k]), "mpmath") for k in JETS3]
    mpmath.mp.dps = 30
    for _ in range(5):
        sec = [mpmath.mpf(rng.randint(300, 2000)) / 1000 for _ in range(5)]
        u1_, u2_, v2_, w2_, g1_ = (mpmath.mpf(rng.randint(-300, 300)) / 1000 for _ in range(5))
        pt = sec + [u1_, u2_, 0, v2_, 0, w2_, 0, g1_]
        for k, fa, fb in zip(JETS3, exact, enh):
            a, b = fa(*pt), fb(*pt)
            assert abs(a - b) <= mpmath.mpf("1e-20") * max(abs(b), 1), (k, a, b)


def test_linear_inertia_is_the_translational_and_rotary_mass(doc):
    """Linear theory: translational and rotary (bending, polar) mass times accelerations, no
    velocity terms, no axial-slope inertia."""
    o = entry(doc, "linear", "3d")["inertia"]
    rho = LOC["rho"]
    assert sp.simplify(parse(o["u"]) - rho * A * LOC["u_tt"]) == 0
    assert sp.simplify(parse(o["v"]) - rho * A * LOC["v_tt"]) == 0
    assert sp.simplify(parse(o["w"]) - rho * A * LOC["w_tt"]) == 0
    assert sp.simplify(parse(o["v1"]) - rho * Iz * LOC["v1_tt"]) == 0
    assert sp.simplify(parse(o["w1"]) - rho * Iy * LOC["w1_tt"]) == 0
    assert sp.simplify(parse(o["g0"]) - rho * (Iy + Iz) * LOC["g0_tt"]) == 0
    assert parse(o["u1"]) == 0
    vel = {LOC[n] for n in NAMES if n.endswith("_t")}
    for k, text in o.items():
        assert not (parse(text).free_symbols & vel), (k, text)
