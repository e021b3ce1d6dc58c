"""The committed fixture file tests/data/reference_stress.json is consistent with the jax route.

(Byte-freshness against the sympy route is `checks/make_fixtures.py --check`, 2-4 min, not run
by default.)
"""
import json
import pathlib

import numpy as np
import pytest

import exact_theory as et

FIXTURE = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "reference_stress.json"


def load():
    return json.loads(FIXTURE.read_text())


def test_fixture_schema():
    doc = load()
    assert doc["generator"] == "checks/make_fixtures.py"
    seen = set()
    for c in doc["cases"]:
        planar = c["fields"] == "planar"
        n = len(et.jets_of(planar))
        assert c["jets"] == list(et.jets_of(planar))
        assert set(c["section"]) == set(et.SECTION_KEYS)
        assert len(c["states"]) == len(c["stress"]) == len(c["tangent"]) >= 20
        assert all(len(s) == n for s in c["stress"])
        assert all(len(T) == n and all(len(r) == n for r in T) for T in c["tangent"])
        seen.add((c["theory"], c["fields"], c["section"]["Iy"] == c["section"]["Iz"]))
    assert len(seen) == 16  # 4 theories x {3d, planar} x {non-circular, circular}


@pytest.mark.parametrize("index", range(16))
def test_fixture_matches_jax_route(index):
    c = load()["cases"][index]
    planar = c["fields"] == "planar"
    for st, N, T in zip(c["states"], c["stress"], c["tangent"]):
        Nj, Tj = et.jax_eval(c["theory"], st, c["section"], planar)
        N, T = np.array(N), np.array(T)
        assert np.abs(Nj - N).max() <= 1e-13 * np.abs(N).max()
        assert np.abs(Tj - T).max() <= 1e-13 * np.abs(T).max()


INERTIA_FIXTURE = FIXTURE.parent / "reference_inertia.json"


def test_inertia_fixture_matches_jax_route():
    """Forces against the jax route (1e-13); the three Jacobians against central differences of
    the jax forces (the full jax Jacobians agree to 1e-13 too, asserted by make_fixtures.py when
    it writes the file; compiling them here would cost ~1 min)."""
    doc = json.loads(INERTIA_FIXTURE.read_text())
    assert doc["generator"] == "checks/make_fixtures.py"
    assert len(doc["cases"]) == 8  # {zero_orientation, exact} x {3d, planar} x 2 sections
    h = 1e-5
    for c in doc["cases"]:
        planar = c["fields"] == "planar"
        sub = c["ordering"] == "zero_orientation"
        jets = c["jets"]
        assert jets == list(et.INERTIA_JETS_PLANAR if planar else et.INERTIA_JETS)

        def F(st):
            return et.jax_inertia_eval(st, c["section"], sub, planar, forces_only=True)[0]

        for i, st in enumerate(c["states"]):
            ref = np.array(c["force"][i])
            assert np.abs(F(st) - ref).max() <= 1e-13 * max(np.abs(ref).max(), 1e-300), c["ordering"]
            if i >= 2:
                continue
            for key, suffix in (("mass", "_tt"), ("gyroscopic", "_t"), ("displacement", "")):
                M = np.array(c[key][i])
                fd = np.zeros_like(M)
                for l, jet in enumerate(jets):
                    plus, minus = dict(st), dict(st)
                    plus[jet + suffix] += h
                    minus[jet + suffix] -= h
                    fd[:, l] = (F(plus) - F(minus)) / (2 * h)
                assert np.allclose(M, fd, rtol=1e-7, atol=1e-8 * max(np.abs(M).max(), 1.0)), (key, c["ordering"])
