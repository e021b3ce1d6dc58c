"""Regenerate tests/data/reference_stress.json and reference_inertia.json (deterministic).

    checks/.venv/bin/python checks/make_fixtures.py            # write
    checks/.venv/bin/python checks/make_fixtures.py --check    # fail if the file is stale

Values come from the sympy route of exact_theory.py (exact symbolic derivatives, evaluated
with mpmath at 40 significant digits at the exact double values of the state, then rounded
to the nearest double), so every number is the correctly rounded value of the theory's
function at the printed state. Each case is also evaluated with the jax route (float64
automatic differentiation, an independent construction of R) and the two must agree to
1e-13 relative before anything is written. Numbers are printed with Python's repr (shortest
string that reads back to the same double, at most 17 significant digits).
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import exact_theory as et  # noqa: E402

OUT = HERE.parent / "tests" / "data" / "reference_stress.json"
OUT_INERTIA = HERE.parent / "tests" / "data" / "reference_inertia.json"
SEED = 20080314
N_STATES = 20
SECTIONS = [
    # non-circular, Iy != Iz, E != 2G (generic values)
    {"name": "rect", "E": 2.3, "G": 0.83, "A": 1.7, "Iy": 0.61, "Iz": 0.29},
    # circular: Iy = Iz = I (the paper's section)
    {"name": "circle", "E": 2.1, "G": 0.79, "A": 1.3, "Iy": 0.43, "Iz": 0.43},
]
ROUTE = (
    "sympy: exact symbolic differentiation of the exact strain energy (full symmetric gradient, "
    "R built algebraically from the jets), evaluated with mpmath at 40 digits and rounded to double; "
    "cross-checked against jax float64 autodiff (R from atan2/atan Euler angles) to 1e-13 relative"
)
NOTE = (
    "stress[i][j] = N_j at states[i]; tangent[i][j][k] = d N_j / d jet_k of that stress as the theory "
    "defines it (enhanced, naive: stresses with v1 = w1 = g0 = 0 substituted, so they and their tangents "
    "do not depend on the given v1, w1, g0, whose tangent columns are zero; linear: W_l; exact: nothing "
    "substituted). States carry random nonzero v1, w1, g0 for every theory: a kernel that fails to "
    "substitute is caught. planar: w = gamma = 0, jets u1, u2, v1, v2."
)


def make_states(rng, planar):
    return [et.random_state(rng, planar) for _ in range(N_STATES)]


def build():
    rng = np.random.default_rng(SEED)
    cases = []
    states_by_fields = {False: make_states(rng, False), True: make_states(rng, True)}
    for planar in (False, True):
        for sec in SECTIONS:
            section = {k: sec[k] for k in et.SECTION_KEYS}
            for theory in et.THEORIES:
                sts = states_by_fields[planar]
                stress, tangent = [], []
                for st in sts:
                    N, T = et.sympy_eval(theory, st, section, planar)
                    Nj, Tj = et.jax_eval(theory, st, section, planar)
                    scale_n = max(np.abs(N).max(), 1e-300)
                    scale_t = max(np.abs(T).max(), 1e-300)
                    if not (np.abs(N - Nj).max() <= 1e-13 * scale_n and np.abs(T - Tj).max() <= 1e-13 * scale_t):
                        raise SystemExit(f"sympy and jax routes disagree: {theory} planar={planar} {st}")
                    stress.append([float(x) for x in N])
                    tangent.append([[float(x) for x in row] for row in T])
                cases.append({
                    "theory": theory,
                    "fields": "planar" if planar else "3d",
                    "section_name": sec["name"],
                    "section": section,
                    "jets": list(et.jets_of(planar)),
                    "states": sts,
                    "stress": stress,
                    "tangent": tangent,
                })
    return {"generator": "checks/make_fixtures.py", "route": ROUTE, "note": NOTE, "seed": SEED, "cases": cases}


INERTIA_SECTIONS = [
    {"name": "rect", "A": 1.7, "Iy": 0.61, "Iz": 0.29, "rho": 1.9},
    {"name": "circle", "A": 1.3, "Iy": 0.43, "Iz": 0.43, "rho": 0.77},
]
N_INERTIA_STATES = 10
INERTIA_ROUTE = (
    "sympy: trace form rho [A d_tt . delta d + tr(S R_tt delta R^T)], S = diag(0, Iz, Iy), R_tt the exact "
    "second time derivative (chain rule through u1, v1, w1, g0 and their rates), then (zero_orientation) "
    "v1 = w1 = g0 = 0 substituted, rates not; mpmath 40 digits, rounded to double; equal (symbolically at "
    "zero orientation, numerically in general) to the paper's Omega form; cross-checked against jax "
    "float64 autodiff to 1e-13 relative"
)
INERTIA_NOTE = (
    "force[i][k] = F_k, the coefficient of delta(jet_k) in the inertia virtual work density int rho "
    "xi_tt . delta xi dA; mass = dF/d(accelerations jet_tt), gyroscopic = dF/d(rates jet_t), "
    "displacement = dF/d(jet values) (row k, column l). States give jet (value), jet_t, jet_tt for every "
    "inertia jet, all random (the values of u, v, w do not enter). zero_orientation is the inertia of the "
    "enhanced and naive theories (they share it); exact substitutes nothing. planar: w = gamma = 0."
)


def build_inertia():
    rng = np.random.default_rng(SEED + 1)
    cases = []
    for planar in (False, True):
        jets = et.INERTIA_JETS_PLANAR if planar else et.INERTIA_JETS
        sts = []
        for _ in range(N_INERTIA_STATES):
            st = {}
            for k in jets:
                st[k] = float(rng.uniform(-0.3, 0.3))
                st[k + "_t"] = float(rng.uniform(-0.5, 0.5))
                st[k + "_tt"] = float(rng.uniform(-0.5, 0.5))
            sts.append(st)
        for sec in INERTIA_SECTIONS:
            section = {k: sec[k] for k in ("A", "Iy", "Iz", "rho")}
            for ordering, sub in (("zero_orientation", True), ("exact", False)):
                out = {"force": [], "mass": [], "gyroscopic": [], "displacement": []}
                for st in sts:
                    ref = et.inertia_eval(st, section, sub, planar)
                    chk = et.jax_inertia_eval(st, section, sub, planar)
                    for a, b in zip(ref, chk):
                        if not np.abs(a - b).max() <= 1e-13 * max(np.abs(a).max(), 1e-300):
                            raise SystemExit(f"inertia routes disagree: {ordering} planar={planar} {st}")
                    out["force"].append([float(x) for x in ref[0]])
                    for key, m in zip(("mass", "gyroscopic", "displacement"), ref[1:]):
                        out[key].append([[float(x) for x in row] for row in m])
                cases.append({
                    "ordering": ordering,
                    "theories": ["enhanced", "naive"] if sub else ["exact"],
                    "fields": "planar" if planar else "3d",
                    "section_name": sec["name"],
                    "section": section,
                    "jets": list(jets),
                    "states": sts,
                    **out,
                })
    return {"generator": "checks/make_fixtures.py", "route": INERTIA_ROUTE, "note": INERTIA_NOTE,
            "seed": SEED + 1, "cases": cases}


def dumps(doc):
    """JSON with one state / stress vector / tangent row per line (diff-friendly, deterministic)."""
    def flat(x):
        return json.dumps(x, separators=(", ", ": "))

    lines = ["{"]
    for key in ("generator", "route", "note", "seed"):
        lines.append(f"  {json.dumps(key)}: {json.dumps(doc[key])},")
    lines.append('  "cases": [')
    for ci, c in enumerate(doc["cases"]):
        lines.append("    {")
        keys = list(c)
        vectors = [k for k in keys if k in ("states", "stress", "force")]
        matrices = [k for k in keys if k in ("tangent", "mass", "gyroscopic", "displacement")]
        for key in keys:
            if key not in vectors + matrices:
                lines.append(f"      {json.dumps(key)}: {flat(c[key])},")
        blocks = []
        for key in vectors:
            blocks.append(f'      "{key}": [\n' + ",\n".join("        " + flat(s) for s in c[key]) + "\n      ]")
        for key in matrices:
            mats = ["        [\n" + ",\n".join("          " + flat(r) for r in T) + "\n        ]" for T in c[key]]
            blocks.append(f'      "{key}": [\n' + ",\n".join(mats) + "\n      ]")
        lines.append(",\n".join(blocks))
        lines.append("    }" + ("," if ci + 1 < len(doc["cases"]) else ""))
    lines.append("  ]")
    lines.append("}")
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="fail if the committed file differs")
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--out-inertia", default=str(OUT_INERTIA))
    args = ap.parse_args()
    stale = False
    for out, builder in ((pathlib.Path(args.out), build), (pathlib.Path(args.out_inertia), build_inertia)):
        text = dumps(builder())
        assert json.loads(text)  # well-formed
        if args.check:
            if not out.exists() or out.read_text() != text:
                print(f"{out} is stale: run checks/make_fixtures.py", file=sys.stderr)
                stale = True
            else:
                print(f"{out} is up to date")
            continue
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
        print(f"wrote {out} ({len(text)} bytes)")
    sys.exit(1 if stale else 0)


if __name__ == "__main__":
    main()
