"""Shared pieces of the full-solve peers (jax_fe.py, casadi_fe.py, work_precision.py). Not in CI.

The discretisation is enbeam's (numerics/basis.rs, runtime/assembly.rs): Hermite cubics, one
value and one slope per field and node, fields (u, v, w, gamma) in 3D or (u, v) in the plane,
``quadrature`` Gauss-Legendre points per element (4 by default), uniform mesh.

* dofs: node-major, per node ``[f, f']`` for each field, so element ``e`` owns the contiguous
  block ``[nd e, nd e + 2 nd)`` (``nd`` = 2 x fields): the tangent is banded.
* jets at a point (exact_theory.JETS3): ``u1 = u', u2 = u'', v1, v2, w1, w2, g0 = gamma,
  g1 = gamma'`` (planar JETS_PLANAR: ``u1, u2, v1, v2``). ``jet = B_g d_e`` with a constant
  ``B_g`` (jets x element dofs) per Gauss point (uniform mesh).
* internal virtual work ``sum_e sum_g w_g h B_g^T N(B_g d_e)``; external: the tip force on the
  value dofs of u, v, w and the paper's moment work ``Mx dgamma - My dw' + Mz dv'`` (the
  enhanced theory always uses it; README "Moments under finite rotations").
* clamped at s = 0: u, v, w, gamma, v', w' fixed (u', gamma' free); planar: u, v, v'.
* Newton as enbeam's (docs/ARCHITECTURE.md, "Convergence criterion"), ``splu`` with the natural
  ordering (the tangent is banded; 15-20 % faster than COLAMD at 4096 3D elements): ``steps`` equal load
  increments, ``rel = |R_free| / max(|R_int|, |lambda F|)``; converged when ``rel <= tol``, or
  after one iteration ``rel <= max(tol, 200 eps (L/h)^3)`` and ``|dq|/|q| <= 1e-8``.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import pathlib
import subprocess
import sys
import tempfile
import time
import tomllib

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
CHECKS = HERE.parent
ROOT = CHECKS.parent
sys.path.insert(0, str(CHECKS))

ENBEAM = pathlib.Path(os.environ.get("ENBEAM_BIN", ROOT / "target" / "release" / "enbeam"))


@dataclasses.dataclass
class Scene:
    path: str
    L: float
    E: float
    G: float
    A: float
    Iy: float
    Iz: float
    force: tuple
    moment: tuple
    planar: bool
    steps: int
    tol: float
    elements: int
    quadrature: int = 4
    max_iterations: int = 30

    @property
    def sec(self):
        return np.array([self.E, self.G, self.A, self.Iy, self.Iz])

    def with_elements(self, n):
        return dataclasses.replace(self, elements=int(n))


def load_scene(path) -> Scene:
    """The subset of the scene schema the peers support (static, clamped start, end loads)."""
    d = tomllib.loads(pathlib.Path(path).read_text())
    sec = d["section"]
    if sec.get("shape") == "circle":
        r = float(sec["radius"])
        A, Iy = math.pi * r * r, math.pi * r**4 / 4
        Iz = Iy
    elif "shape" in sec:
        raise ValueError("peers support shape = circle or A, Iy, Iz")
    else:
        A, Iy, Iz = float(sec["A"]), float(sec["Iy"]), float(sec["Iz"])
    assert d["model"].get("theory", "enhanced") == "enhanced", "peers implement the enhanced theory"
    assert d.get("mesh", {}).get("basis", "hermite") == "hermite"
    bcs = d.get("bc", [])
    assert len(bcs) == 1 and bcs[0]["at"] == "start" and bcs[0]["kind"] == "clamped", bcs
    F, M = np.zeros(3), np.zeros(3)
    for ld in d.get("load", []):
        assert ld["at"] in ("end", float(d["beam"]["length"])), ld
        assert ld.get("moment_kind", "dead") in ("dead", "paper")  # enhanced: always the paper's work
        F += np.array(ld.get("force", [0, 0, 0]), float)
        M += np.array(ld.get("moment", [0, 0, 0]), float)
    fields = d["model"].get("fields", "auto")
    planar = fields == "planar" or (fields == "auto" and F[2] == 0 and M[0] == 0 and M[1] == 0)
    an = d.get("analysis", {})
    assert an.get("kind", "static") == "static"
    return Scene(str(path), float(d["beam"]["length"]), float(sec["E"]), float(sec["G"]), A, Iy, Iz,
                 tuple(F), tuple(M), planar, int(an.get("steps", 1)), float(an.get("tolerance", 1e-10)),
                 int(d.get("mesh", {}).get("elements", 20)), int(d.get("mesh", {}).get("quadrature", 4)),
                 int(an.get("max_iterations", 30)))


def gauss01(nq):
    x, w = np.polynomial.legendre.leggauss(nq)
    return (x + 1) / 2, w / 2


def hermite(xi, h):
    """Values, d/ds, d2/ds2 of the 4 Hermite cubics (value0, slope0, value1, slope1) on [0, h]."""
    N = np.array([1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3, h * (-xi**2 + xi**3)])
    D1 = np.array([-6 * xi + 6 * xi**2, h * (1 - 4 * xi + 3 * xi**2), 6 * xi - 6 * xi**2, h * (-2 * xi + 3 * xi**2)]) / h
    D2 = np.array([-6 + 12 * xi, h * (-4 + 6 * xi), 6 - 12 * xi, h * (-2 + 6 * xi)]) / h**2
    return N, D1, D2


class Mesh:
    """Dof layout, B matrices, loads, fixed dofs and the CSC pattern of the free tangent."""

    def __init__(self, sc: Scene):
        self.sc = sc
        n = self.n = sc.elements
        self.nf = 2 if sc.planar else 4
        self.nd = 2 * self.nf  # dofs per node
        self.ne_dof = 2 * self.nd
        self.ndof = self.nd * (n + 1)
        self.h = h = sc.L / n
        xs, ws = gauss01(sc.quadrature)
        self.wq = ws * h
        nj = 2 * self.nf
        B = np.zeros((len(xs), nj, self.ne_dof))
        for g, xi in enumerate(xs):
            N, D1, D2 = hermite(xi, h)
            for f in range(self.nf):
                cols = [f * 2, f * 2 + 1, self.nd + f * 2, self.nd + f * 2 + 1]
                if f < 3:  # u, v, w: jets (f', f'')
                    B[g, 2 * f, cols] = D1
                    B[g, 2 * f + 1, cols] = D2
                else:  # gamma: jets (g0, g1) = (gamma, gamma')
                    B[g, 2 * f, cols] = N
                    B[g, 2 * f + 1, cols] = D1
        self.B = B
        # element dof indices (n, 16)
        self.edofs = (self.nd * np.arange(n))[:, None] + np.arange(self.ne_dof)[None, :]
        # fixed at s = 0 (node 0): u, v, w, gamma values and v', w' slopes
        if sc.planar:
            fixed = [0, 2, 3]  # u, v, v'
        else:
            fixed = [0, 2, 3, 4, 5, 6]  # u, v, v', w, w', gamma
        self.fixed = np.array(fixed)
        free = np.ones(self.ndof, bool)
        free[self.fixed] = False
        self.free = np.nonzero(free)[0]
        # external load at the tip node
        F = np.zeros(self.ndof)
        t = self.nd * n
        Fx, Fy, Fz = sc.force
        Mx, My, Mz = sc.moment
        F[t + 0] += Fx
        F[t + 2] += Fy
        F[t + 3] += Mz  # Mz dv'
        if not sc.planar:
            F[t + 4] += Fz
            F[t + 5] += -My  # -My dw'
            F[t + 6] += Mx  # Mx dgamma
        self.F = F
        # CSC pattern of the free-free tangent, and where each element entry goes
        gidx = -np.ones(self.ndof, np.int64)
        gidx[self.free] = np.arange(len(self.free))
        ed = gidx[self.edofs]  # (n, 16) free index or -1
        rows = np.repeat(ed[:, :, None], self.ne_dof, axis=2)  # K_e[a, b]: row a, col b
        cols = np.repeat(ed[:, None, :], self.ne_dof, axis=1)
        ok = (rows >= 0) & (cols >= 0)
        nfree = len(self.free)
        key = cols.astype(np.int64) * nfree + rows
        ukey = np.unique(key[ok])
        self.indptr = np.searchsorted(ukey // nfree, np.arange(nfree + 1)).astype(np.int32)
        self.indices = (ukey % nfree).astype(np.int32)
        pos = np.full(key.shape, len(ukey), np.int64)  # dump slot for fixed entries
        pos[ok] = np.searchsorted(ukey, key[ok])
        self.scatter = pos.reshape(-1)  # per (e, a, b), row-major K_e
        self.nnz = len(ukey)
        self.nfree = nfree

    def tip(self, d):
        t = self.nd * self.n
        if self.sc.planar:
            return np.array([d[t], d[t + 2], 0.0, 0.0])
        return np.array([d[t], d[t + 2], d[t + 4], d[t + 6]])

    def csc(self, data):
        import scipy.sparse as sps

        return sps.csc_matrix((data[: self.nnz], self.indices, self.indptr), shape=(self.nfree, self.nfree))


def newton(mesh: Mesh, assemble, permc_spec="NATURAL", verbose=False):
    """Load-stepped Newton. ``assemble(d) -> (R_int (ndof,), K_data (>= nnz,))``.

    Returns dict: tip, iterations, converged, seconds (assembly, linear, total)."""
    from scipy.sparse.linalg import splu

    sc = mesh.sc
    d = np.zeros(mesh.ndof)
    floor = 200 * np.finfo(float).eps * (sc.L / mesh.h) ** 3
    t_asm = t_lin = 0.0
    t0 = time.perf_counter()
    iters = 0
    converged = True
    history = []
    for k in range(1, sc.steps + 1):
        lam = k / sc.steps
        Fl = lam * mesh.F
        ok = False
        inc = math.inf
        for it in range(sc.max_iterations + 1):
            ta = time.perf_counter()
            Rint, Kd = assemble(d)
            t_asm += time.perf_counter() - ta
            R = Rint - Fl
            Rf = R[mesh.free]
            rel = np.linalg.norm(Rf) / max(np.linalg.norm(Rint), np.linalg.norm(Fl), 1e-300)
            history.append((k, it, rel, inc))
            if rel <= sc.tol or (it >= 1 and rel <= max(sc.tol, floor) and inc <= 1e-8):
                ok = True
                break
            if it == sc.max_iterations:
                break
            tl = time.perf_counter()
            dx = splu(mesh.csc(Kd), permc_spec=permc_spec).solve(-Rf)
            t_lin += time.perf_counter() - tl
            d[mesh.free] += dx
            inc = np.linalg.norm(dx) / max(np.linalg.norm(d), 1e-300)
            iters += 1
        converged &= ok
    total = time.perf_counter() - t0
    if verbose:
        for row in history:
            print("  step %d it %d rel %.3e inc %.3e" % row)
    return {"tip": mesh.tip(d), "d": d, "iterations": iters, "converged": bool(converged),
            "assembly_s": t_asm, "linear_s": t_lin, "total_s": total, "history": history}


def write_scene(sc: Scene, directory) -> pathlib.Path:
    """A copy of the scene's TOML with [mesh] elements replaced (same everything else)."""
    text = pathlib.Path(sc.path).read_text()
    d = tomllib.loads(text)
    out = []
    section = None
    done = False
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("["):
            section = s.strip("[]").strip()
        if section == "mesh" and s.startswith("elements"):
            line = f"elements = {sc.elements}"
            done = True
        out.append(line)
    if not done:
        assert "mesh" not in d, "mesh table without elements"
        out += ["", "[mesh]", f"elements = {sc.elements}"]
    p = pathlib.Path(directory) / f"{pathlib.Path(sc.path).stem}_{sc.elements}.toml"
    p.write_text("\n".join(out) + "\n")
    return p


def enbeam_solve(sc: Scene, workdir=None, repeat=0):
    """One `enbeam solve` process: (tip (4,), wall seconds of the process, summary.json).
    With ``repeat`` > 0 the process also solves the scene ``repeat`` more times
    (`--repeat`, summary.json ``timings.repeat``: the warm in-process figures)."""
    workdir = pathlib.Path(workdir or tempfile.mkdtemp(prefix="enbeam_wp_"))
    scene = write_scene(sc, workdir)
    out = workdir / f"out_{sc.elements}"
    cmd = [str(ENBEAM), "solve", str(scene), "--out", str(out)]
    if repeat > 0:
        cmd += ["--repeat", str(repeat)]
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if r.returncode not in (0, 1):
        raise RuntimeError(f"enbeam failed ({r.returncode}): {r.stderr}")
    summ = json.loads((out / "summary.json").read_text())
    return np.array(summ["tip"], float), wall, summ


def rel_err(a, b):
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


def loadavg():
    return "%.2f %.2f %.2f" % os.getloadavg()
