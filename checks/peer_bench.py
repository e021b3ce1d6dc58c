"""Peer implementations of the enhanced 3D static stress + tangent, timed per quadrature point.

    checks/.venv/bin/python checks/peer_bench.py [--points 1000 1000000] [--repeat 7]
    # casadi peer: checks/.venv/bin/pip install -r checks/requirements-bench.txt (needs gcc)

Not run in CI. Peers (all evaluate N (8) and the dense tangent dN/djet (8x8) per point):

* jax-ad:     jax.jit(vmap(the AD route of exact_theory.py)): grad of the exact strain energy,
              zero orientation substituted, jacfwd; XLA fuses and simplifies the whole graph.
* jax-closed: jax.jit(vmap(...)) of the closed forms of EQUATIONS.md typed in (bench only),
              tangent by jacfwd.
* numpy-closed: the closed form stress + hand-written tangent entries, vectorised numpy.
* casadi-c:   (if casadi and gcc are available) the enhanced stress derived in CasADi SX from
              the same exact kinematics (gradient, substitution, jacobian), C code generated
              with CasADi's codegen and compiled with gcc -O3 -march=native; a C loop over the
              points calls it (timing includes nothing but the loop). Op counts printed.

For 10^6 points the data (8 doubles in, 72 out per point: 640 MB) is processed in chunks
of 10^5 points (out of cache either way); the time is summed over the chunks.
"""
from __future__ import annotations

import argparse
import ctypes
import os
import pathlib
import platform
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import exact_theory as et  # noqa: E402

SECTION = {"E": 2.3, "G": 0.83, "A": 1.7, "Iy": 0.61, "Iz": 0.29}
CHUNK = 100_000


def machine_info():
    model = "?"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import jax

    return {
        "nproc": os.cpu_count(),
        "affinity": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "cpu": model,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "jax": jax.__version__,
        "XLA_FLAGS": os.environ.get("XLA_FLAGS", ""),
        "loadavg": "%.1f %.1f %.1f" % os.getloadavg(),
    }


def random_points(n, seed=1):
    rng = np.random.default_rng(seed)
    lo = np.array([-0.3, -0.5, -0.3, -0.5, -0.3, -0.5, -0.3, -0.5])
    return rng.uniform(lo, -lo, size=(n, 8))


def timeit(fn, repeat):
    fn()  # warm-up / compile
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


# ----------------------------------------------------------------------------------------
# peers
# ----------------------------------------------------------------------------------------

def jax_ad_peer():
    jax, jnp = et._jax()
    f = et.jax_functions()  # noqa: F841  (builds the route)
    fns = et._jax_functions()
    N = fns[("enhanced", False)]["stress"]  # jitted; vmap the un-jitted inner through jit again
    T = fns[("enhanced", False)]["tangent"]
    batched = jax.jit(jax.vmap(lambda q, s: (N(q, s), T(q, s)), in_axes=(0, None)))
    sec = jnp.asarray(et._secvec(SECTION))

    def run(Q):
        out = batched(Q, sec)
        jax.block_until_ready(out)
        return out

    return run


def closed_stress_jnp(jnp, q, s):
    E, G, A, Iy, Iz = s[0], s[1], s[2], s[3], s[4]
    u1, u2, v1, v2, w1, w2, g0, g1 = (q[i] for i in range(8))
    p = 1.0 + u1
    ip = 1.0 / p
    ip2 = ip * ip
    ip3 = ip2 * ip
    return jnp.array([
        E * A * u1 - (E * Iz * v2 * v2 + E * Iy * w2 * w2) * ip3,
        0.0 * u1,
        -E * Iz * u2 * v2 * ip3 - (E - G) * Iy * g1 * w2 * ip2,
        E * Iz * v2 * ip2,
        -E * Iy * u2 * w2 * ip3 + G * (Iy + Iz) * g1 * v2 * ip2 + (E - G) * Iz * g1 * v2 * ip2,
        E * Iy * w2 * ip2,
        E * (Iz - Iy) * v2 * w2 * ip2,
        G * (Iy + Iz) * g1,
    ])


def jax_closed_peer():
    jax, jnp = et._jax()

    def NT(q, s):
        N = closed_stress_jnp(jnp, q, s)
        return N, jax.jacfwd(lambda x: closed_stress_jnp(jnp, x, s))(q)

    batched = jax.jit(jax.vmap(NT, in_axes=(0, None)))
    sec = jnp.asarray(et._secvec(SECTION))

    def run(Q):
        out = batched(Q, sec)
        jax.block_until_ready(out)
        return out

    return run


def numpy_closed_peer():
    E, G, A, Iy, Iz = (SECTION[k] for k in et.SECTION_KEYS)

    def run(Q):
        u1, u2, v2, w2, g1 = Q[:, 0], Q[:, 1], Q[:, 3], Q[:, 5], Q[:, 7]
        n = len(Q)
        ip = 1.0 / (1.0 + u1)
        ip2 = ip * ip
        ip3 = ip2 * ip
        ip4 = ip2 * ip2
        N = np.zeros((n, 8))
        T = np.zeros((n, 8, 8))
        a, b = E * Iz * v2, E * Iy * w2
        N[:, 0] = E * A * u1 - (a * v2 + b * w2) * ip3
        N[:, 2] = -a * u2 * ip3 - (E - G) * Iy * g1 * w2 * ip2
        N[:, 3] = a * ip2
        c = (G * (Iy + Iz) + (E - G) * Iz) * g1
        N[:, 4] = -b * u2 * ip3 + c * v2 * ip2
        N[:, 5] = b * ip2
        N[:, 6] = E * (Iz - Iy) * v2 * w2 * ip2
        N[:, 7] = G * (Iy + Iz) * g1
        T[:, 0, 0] = E * A + 3 * (a * v2 + b * w2) * ip4
        T[:, 0, 3] = -2 * a * ip3
        T[:, 0, 5] = -2 * b * ip3
        T[:, 2, 0] = 3 * a * u2 * ip4 + 2 * (E - G) * Iy * g1 * w2 * ip3
        T[:, 2, 1] = -a * ip3
        T[:, 2, 3] = -E * Iz * u2 * ip3
        T[:, 2, 5] = -(E - G) * Iy * g1 * ip2
        T[:, 2, 7] = -(E - G) * Iy * w2 * ip2
        T[:, 3, 0] = -2 * a * ip3
        T[:, 3, 3] = E * Iz * ip2
        T[:, 4, 0] = 3 * b * u2 * ip4 - 2 * c * v2 * ip3
        T[:, 4, 1] = -b * ip3
        T[:, 4, 3] = c * ip2
        T[:, 4, 5] = -E * Iy * u2 * ip3
        T[:, 4, 7] = (G * (Iy + Iz) + (E - G) * Iz) * v2 * ip2
        T[:, 5, 0] = -2 * b * ip3
        T[:, 5, 5] = E * Iy * ip2
        T[:, 6, 0] = -2 * E * (Iz - Iy) * v2 * w2 * ip3
        T[:, 6, 3] = E * (Iz - Iy) * w2 * ip2
        T[:, 6, 5] = E * (Iz - Iy) * v2 * ip2
        T[:, 7, 7] = G * (Iy + Iz)
        return N, T

    return run


CASADI_DRIVER = r"""
#include <stddef.h>
typedef long long casadi_int;
int enh(const double** arg, double** res, casadi_int* iw, double* w, int mem);
void loop(const double* q, const double* sec, double* N, double* T, long n) {
    double w[%(nw)d];
    casadi_int iw[%(niw)d + 1];
    for (long i = 0; i < n; ++i) {
        const double* arg[2] = {q + 8 * i, sec};
        double* res[2] = {N + 8 * i, T + 64 * i};
        enh(arg, res, iw, w, 0);
    }
}
"""


def casadi_peer():
    try:
        import casadi as ca
    except ImportError:
        return None, "casadi not installed (pip install -r checks/requirements-bench.txt)"
    if shutil.which("gcc") is None:
        return None, "gcc not found"
    q = ca.SX.sym("q", 8)
    s = ca.SX.sym("s", 5)
    u1, u2, v1, v2, w1, w2, g0, g1 = (q[i] for i in range(8))
    E, G, A, Iy, Iz = (s[i] for i in range(5))

    def rot(o):
        u1, v1, w1, g0 = o[0], o[1], o[2], o[3]
        p = 1 + u1
        al = ca.atan2(v1, p)
        r = ca.sqrt(p * p + v1 * v1)
        be = -ca.atan(w1 / r)
        c, si = ca.cos(al), ca.sin(al)
        R3 = ca.vertcat(ca.horzcat(c, si, 0), ca.horzcat(-si, c, 0), ca.horzcat(0, 0, 1))
        c, si = ca.cos(be), ca.sin(be)
        R2 = ca.vertcat(ca.horzcat(c, 0, -si), ca.horzcat(0, 1, 0), ca.horzcat(si, 0, c))
        c, si = ca.cos(g0), ca.sin(g0)
        R1 = ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, si), ca.horzcat(0, -si, c))
        return R1 @ R2 @ R3

    o = ca.vertcat(u1, v1, w1, g0)
    ods = ca.vertcat(u2, v2, w2, g1)
    R = rot(o)
    Rs = ca.reshape(ca.jtimes(ca.reshape(R, 9, 1), o, ods), 3, 3)

    def sq(c0, c1, c2):
        return A * c0**2 + Iz * c1**2 + Iy * c2**2

    W = (E * sq(u1, Rs[1, 0], Rs[2, 0])
         + 4 * G * (sq((R[1, 0] + v1) / 2, Rs[1, 1] / 2, Rs[2, 1] / 2) + sq((R[2, 0] + w1) / 2, Rs[1, 2] / 2, Rs[2, 2] / 2))) / 2
    N = ca.gradient(W, q)
    N = ca.substitute(N, ca.vertcat(v1, w1, g0), ca.DM.zeros(3))
    N = ca.simplify(N) if hasattr(ca, "simplify") else N
    T = ca.densify(ca.jacobian(N, q))
    f = ca.Function("enh", [q, s], [N, ca.reshape(T.T, 64, 1)])  # row-major tangent
    d = pathlib.Path(tempfile.mkdtemp(prefix="casadi_bench_"))
    cg = ca.CodeGenerator("enh.c", {"with_header": False})
    cg.add(f)
    cg.generate(str(d) + "/")
    sz_w = f.sz_w()
    sz_iw = f.sz_iw()
    (d / "driver.c").write_text(CASADI_DRIVER % {"nw": max(sz_w, 1), "niw": max(sz_iw, 1)})
    so = d / "libenh.so"
    t = time.perf_counter()
    subprocess.run(["gcc", "-O3", "-march=native", "-shared", "-fPIC", "-o", str(so), str(d / "enh.c"), str(d / "driver.c"), "-lm"],
                   check=True)
    t_cc = time.perf_counter() - t
    lib = ctypes.CDLL(str(so))
    P = ctypes.POINTER(ctypes.c_double)
    lib.loop.argtypes = [P, P, P, P, ctypes.c_long]
    sec = np.ascontiguousarray(et._secvec(SECTION))
    code = (d / "enh.c").read_text()
    info = f"casadi {ca.__version__}: {f.n_instructions()} instructions, {f.n_nodes()} nodes, gcc {t_cc:.2f} s"

    buffers = {}

    def run(Q):
        Q = np.ascontiguousarray(Q)
        n = len(Q)
        if n not in buffers:  # outputs allocated (and faulted in) once per size, as a solver would
            buffers[n] = (np.zeros((n, 8)), np.zeros((n, 8, 8)))
        Nout, Tout = buffers[n]
        lib.loop(Q.ctypes.data_as(P), sec.ctypes.data_as(P), Nout.ctypes.data_as(P), Tout.ctypes.data_as(P), n)
        return Nout, Tout

    del code
    return run, info


# ----------------------------------------------------------------------------------------

def check_against_reference(run, name):
    Q = random_points(5, seed=3)
    N, T = (np.asarray(x) for x in run(Q))
    for i in range(5):
        st = dict(zip(et.JETS3, Q[i]))
        Nr, Tr = et.jax_eval("enhanced", st, SECTION)
        eN = np.abs(N[i] - Nr).max() / np.abs(Nr).max()
        eT = np.abs(T[i] - Tr).max() / np.abs(Tr).max()
        if not (eN < 1e-12 and eT < 1e-12):
            raise SystemExit(f"{name}: disagrees with the AD route (rel {eN:.2e}, {eT:.2e})")


def bench(run, n, repeat):
    if n <= CHUNK:
        Q = random_points(n)
        return timeit(lambda: run(Q), repeat)
    Q = random_points(CHUNK)
    chunks = n // CHUNK
    return timeit(lambda: [run(Q) for _ in range(chunks)], max(1, repeat // 3))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, nargs="+", default=[1000, 1_000_000])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    info = machine_info()
    print("machine:", ", ".join(f"{k}={v}" for k, v in info.items()))
    peers = [("jax-ad", jax_ad_peer()), ("jax-closed", jax_closed_peer()), ("numpy-closed", numpy_closed_peer())]
    cas, msg = casadi_peer()
    print("casadi:", msg)
    if cas is not None:
        peers.append(("casadi-c", cas))
    for name, run in peers:
        check_against_reference(run, name)
    print(f"{'peer':14s} " + " ".join(f"{n:>14d}" for n in args.points) + "   (ns per point, stress + dense 8x8 tangent, best of repeats)")
    for name, run in peers:
        row = []
        for n in args.points:
            t = bench(run, n, args.repeat)
            row.append(t / n * 1e9)
        print(f"{name:14s} " + " ".join(f"{x:14.1f}" for x in row))


if __name__ == "__main__":
    main()
