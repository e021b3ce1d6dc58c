"""Work-precision benchmark: enbeam vs JAX+SciPy (jax_fe.py) vs CasADi (casadi_fe.py). Not in CI.

    checks/.venv-bench/bin/python checks/peers/work_precision.py [--max-elements 4096] [--repeat 5]
        [--budget 240] [--process-meshes 16,256,4096] [--png docs/work-precision.png]
        [--append-md docs/BENCHMARKS.md] [--json out/work_precision.json]

Scenes: scenes/default.toml (3D, enhanced) and scenes/large_deflection.toml as given (theory
"enhanced", planar: fields "auto" with an in-plane load), meshes 1, 2, 4, ... elements, the
same Hermite / 4-point Gauss discretisation in all three implementations (fe_common.py).

* tip error: ``|tip - tip_inf|_2 / |tip_inf|_2`` over (u, v, w, gamma); ``tip_inf`` is the
  Richardson extrapolation ``T_n + (T_n - T_{n/2}) / 15`` (Hermite: the tip converges like
  h^4) of enbeam's tips at the largest ``n`` whose ratio of successive differences
  ``|T_{n/2} - T_{n/4}| / |T_n - T_{n/2}|`` and all before it are in [12, 20] (order 3.6-4.3).
* times, interleaved per mesh (one round = one enbeam process, one JAX solve, one CasADi
  solve; ``--repeat`` rounds, 3 when a peer solve takes over 2 s), medians:
  - enbeam per process: wall time of ``enbeam solve SCENE --out DIR --repeat R`` minus
    nothing (parse, the first solve, the R repeats, and the outputs summary.json, fields.csv,
    beam.vtk, plot.png, plot.svg), summary.json ``timings.total_s`` (the first solve of the
    process: page faults and cold code included) and ``timings.repeat.total_s_median`` (the
    median of the R warm repeats in the same process, ``--enbeam-repeat``, the figure that
    compares with the peers' in-process solves after setup); the process wall is measured
    from a separate run without ``--repeat``;
  - JAX and CasADi in-process after setup: the Newton solve from d = 0 (all load steps),
    setup (JAX: jit trace + XLA compile per mesh; CasADi: SX + codegen + gcc once per field
    set, scatter maps per mesh) reported apart;
  - per process (``--process-meshes``): ``python jax_fe.py / casadi_fe.py --no-enbeam`` wall
    time (import, compile, one solve).
  A peer stops refining once its time on the scene exceeds ``--budget`` seconds.
* equal error = same mesh: the three discretisations are identical, so at a mesh the tip
  errors agree to round-off (the table lists the largest disagreement); speed-up ratios
  are taken mesh by mesh from the same round of runs.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

import fe_common as fc  # noqa: E402

SCENES = {"default (3D)": "scenes/default.toml", "large_deflection (planar)": "scenes/large_deflection.toml"}


def machine():
    model = "?"
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name"):
                model = line.split(":", 1)[1].strip()
    except OSError:
        pass
    import casadi
    import jax
    import scipy

    gcc = subprocess.run(["gcc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    return {"nproc": os.cpu_count(), "cpu": model, "python": platform.python_version(), "jax": jax.__version__,
            "scipy": scipy.__version__, "casadi": casadi.__version__, "gcc": gcc}


def reference(tips):
    """Richardson extrapolation (exponent 4) of enbeam's tips; returns (tip_inf, n, note)."""
    ns = sorted(tips)
    D = {n: np.linalg.norm(tips[n] - tips[n // 2]) for n in ns if n // 2 in tips}
    best = None
    for n in ns:
        if n // 4 not in tips:
            continue
        r = D[n // 2] / max(D[n], 1e-300)
        if 12 <= r <= 20:
            best = (n, r)
        else:
            break
    if best is None:
        raise RuntimeError("no mesh pair in the h^4 regime")
    n, r = best
    ref = tips[n] + (tips[n] - tips[n // 2]) / 15
    return ref, n, f"Richardson (h^4) from enbeam's n = {n // 2} and {n} (difference ratio {r:.1f})"


def run_scene(label, path, a, log):
    import casadi_fe as cf
    import jax_fe as jf

    sc0 = fc.load_scene(fc.ROOT / path)
    work = pathlib.Path(tempfile.mkdtemp(prefix="wp_"))
    rows = []
    spent = {"jax": 0.0, "casadi": 0.0}
    alive = {"jax": True, "casadi": True}
    n = 1
    t_cc = None
    while n <= a.max_elements:
        sc = sc0.with_elements(n)
        row = {"n": n, "load_start": fc.loadavg()}
        peers = {}
        for name, mod in (("jax", jf), ("casadi", cf)):
            if not alive[name]:
                continue
            t = time.perf_counter()
            if name == "jax":
                mesh, asm, t_setup = mod.setup(sc)
            else:
                mesh, asm, t_setup, info = mod.setup(sc)
                t_cc = {k: info[k] for k in ("sx_s", "codegen_s", "gcc_s", "n_instructions", "nnz_Ke")}
            spent[name] += time.perf_counter() - t
            peers[name] = (mesh, asm)
            row[f"{name}_setup_s"] = t_setup
        times = {"enbeam_wall": [], "enbeam_total": [], "enbeam_warm": [], "jax": [], "casadi": []}
        tips = {}
        iters = {}
        rounds = a.repeat
        k = 0
        while k < rounds:
            tip, wall, summ = fc.enbeam_solve(sc, work)
            times["enbeam_wall"].append(wall)
            times["enbeam_total"].append(summ["timings"]["total_s"])
            if a.enbeam_repeat > 0 and summ["converged"]:
                _, _, summ_r = fc.enbeam_solve(sc, work, repeat=a.enbeam_repeat)
                times["enbeam_warm"].append(summ_r["timings"]["repeat"]["total_s_median"])
            tips["enbeam"] = tip
            row["enbeam_iterations"] = (summ.get("newton") or {}).get("total_iterations")
            if not summ["converged"]:
                row["enbeam_message"] = summ.get("message")
            for name, (mesh, asm) in peers.items():
                t = time.perf_counter()
                r = fc.newton(mesh, asm)
                spent[name] += time.perf_counter() - t
                times[name].append(r["total_s"])
                tips[name] = r["tip"]
                iters[name] = r["iterations"]
                row[f"{name}_converged"] = r["converged"]
                if r["total_s"] > 2.0:
                    rounds = min(rounds, 3)
            k += 1
        for key, v in times.items():
            if v:
                row[key + "_s"] = float(np.median(v))
                row[key + "_all"] = v
        row["tips"] = {k: [float(x) for x in v] for k, v in tips.items()}
        row["iterations"] = {k: (v if isinstance(v, (int, float)) else None) for k, v in iters.items()}
        row["load_end"] = fc.loadavg()
        rows.append(row)
        msg = "  ".join(f"{k} {row[k + '_s']:.3e}" for k in times if k + "_s" in row)
        log(f"[{label}] n = {n}: {msg}  (load {row['load_end']})")
        for name in list(peers):
            if spent[name] > a.budget:
                alive[name] = False
                log(f"[{label}] {name} stops after n = {n}: {spent[name]:.0f} s spent > budget {a.budget:.0f} s")
        del peers
        n *= 2
    tipsE = {r["n"]: np.array(r["tips"]["enbeam"]) for r in rows}
    ref, nref, note = reference(tipsE)
    for r in rows:
        r["err"] = {k: fc.rel_err(v, ref) for k, v in r["tips"].items()}
    # per process runs of the peers
    proc = []
    for n in a.process_meshes:
        if n > a.max_elements:
            continue
        ent = {"n": n}
        for name, script in (("jax", "jax_fe.py"), ("casadi", "casadi_fe.py")):
            if not any(r["n"] == n and f"{name}_s" in r for r in rows):
                continue
            walls = []
            for _ in range(a.process_repeat):
                cmd = [sys.executable, str(fc.HERE / script), str(fc.ROOT / path), "--elements", str(n), "--repeat", "1", "--no-enbeam"]
                if name == "casadi":
                    cmd.append("--no-check")
                t = time.perf_counter()
                subprocess.run(cmd, check=True, capture_output=True)
                walls.append(time.perf_counter() - t)
            ent[name] = float(np.median(walls))
            ent[name + "_all"] = walls
        ent["load"] = fc.loadavg()
        log(f"[{label}] per process n = {n}: {ent}")
        proc.append(ent)
    return {"label": label, "path": path, "planar": sc0.planar, "ref": [float(x) for x in ref], "ref_n": nref,
            "ref_note": note, "rows": rows, "process": proc, "compile": t_cc}


def plot(results, png):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(6.4 * len(results), 5.2))
    axes = np.atleast_1d(axes)
    floor = 1e-17
    styles = [("enbeam_warm", "enbeam (in-process, warm: --repeat median)", "enbeam", "D-", "C4"),
              ("enbeam_total", "enbeam (in-process, first solve of a process: total_s)", "enbeam", "o-", "C0"),
              ("enbeam_wall", "enbeam (one process per solve, wall)", "enbeam", "s--", "C0"),
              ("jax", "JAX + SciPy (in-process, after jit)", "jax", "^-", "C1"),
              ("casadi", "CasADi codegen C + SciPy (in-process, after gcc)", "casadi", "v-", "C2")]
    for ax, res in zip(axes, results):
        for key, lab, impl, st, col in styles:
            pts = [(r[key + "_s"], max(r["err"][impl], floor), r["n"]) for r in res["rows"] if key + "_s" in r]
            if not pts:
                continue
            t, e, ns = zip(*pts)
            ax.loglog(t, e, st, color=col, label=lab, ms=4, mfc="none" if "--" in st else col)
            if key == "enbeam_total":
                for ti, ei, ni in zip(t, e, ns):
                    if ni in (1, 4, 16, 64, 256, 1024, 4096):
                        ax.annotate(f"n={ni}", (ti, ei), textcoords="offset points", xytext=(-8, -12), fontsize=7)
        for impl, mk, col in (("jax", "^", "C1"), ("casadi", "v", "C2")):
            pp = [(p[impl], p["n"]) for p in res["process"] if impl in p]
            for t, n in pp:
                r = next(r for r in res["rows"] if r["n"] == n)
                ax.loglog([t], [max(r["err"][impl], floor)], mk, color=col, ms=9, mfc="none")
        ax.plot([], [], "k^", mfc="none", ms=9, label="peer, one process per solve (import + compile + solve)")
        ax.set_xlabel("wall time per solve [s]")
        ax.set_ylabel("relative tip error |tip - tip_inf| / |tip_inf|")
        ax.set_title(f"{res['label']}: {res['path']}\n(tip_inf: {res['ref_note']})", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.text(0.02, 0.02, "flattening / rise at small errors: round-off floor", transform=ax.transAxes, fontsize=8)
    axes[0].legend(fontsize=7, loc="upper right")
    fig.suptitle("Work-precision, enhanced theory static cantilever: enbeam vs JAX+SciPy vs CasADi (same Hermite mesh)")
    fig.tight_layout()
    fig.savefig(png, dpi=130)


def table(res):
    out = [f"**{res['label']}** (`{res['path']}`; tip_inf = {np.array2string(np.array(res['ref']), precision=12)}, "
           f"{res['ref_note']})", "",
           "| n | tip error: enbeam / JAX / CasADi | Newton iterations: enbeam / JAX / CasADi | enbeam process wall [s] | enbeam total_s [s] | "
           "enbeam warm [s] | JAX+SciPy solve [s] | CasADi solve [s] | JAX / enbeam (total_s) | CasADi / enbeam (total_s) | "
           "JAX / enbeam (warm) | CasADi / enbeam (warm) | JAX / enbeam (process) | "
           "CasADi / enbeam (process) | JAX jit [s] | load avg (1 min) |",
           "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in res["rows"]:
        def g(k):
            return r.get(k + "_s")
        def f(x, fmt="%.3e"):
            return "-" if x is None else fmt % x
        def ratio(a, b):
            return None if a is None or b is None else a / b
        def three(d, fmt):
            return " / ".join("-" if d.get(k) is None else fmt % d[k] for k in ("enbeam", "jax", "casadi"))
        it = dict(r["iterations"])
        it["enbeam"] = r.get("enbeam_iterations")
        out.append("| %d | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            r["n"], three(r["err"], "%.2e"), three(it, "%d"), f(g("enbeam_wall")), f(g("enbeam_total")), f(g("enbeam_warm")),
            f(g("jax")), f(g("casadi")), f(ratio(g("jax"), g("enbeam_total")), "%.1f"), f(ratio(g("casadi"), g("enbeam_total")), "%.1f"),
            f(ratio(g("jax"), g("enbeam_warm")), "%.1f"), f(ratio(g("casadi"), g("enbeam_warm")), "%.1f"),
            f(ratio(g("jax"), g("enbeam_wall")), "%.2f"), f(ratio(g("casadi"), g("enbeam_wall")), "%.2f"),
            f(r.get("jax_setup_s"), "%.2f"), r["load_end"].split()[0]))
    if res["process"]:
        out += ["", "Peers one process per solve (median wall [s], import + compile + one solve; enbeam process from the table):", ""]
        for p in res["process"]:
            out.append(f"- n = {p['n']}: JAX {p.get('jax', float('nan')):.2f} s, CasADi {p.get('casadi', float('nan')):.2f} s "
                       f"(load {p['load']})")
    return "\n".join(out)


TARGETS = (1e-6, 1e-8, 1e-10, 1e-12)


def frontier(res, key, impl, target):
    """Least median time of `key` over the meshes whose `impl` tip error is <= target: (t, n)."""
    c = [(r[key + "_s"], r["n"]) for r in res["rows"] if key + "_s" in r and r["err"][impl] <= target]
    return min(c) if c else (None, None)


def equal_error_table(res):
    out = [f"Speed-up at equal error, {res['label']}: the least time (median, over the meshes of the table) at which each "
           "implementation's tip error is at or below the target, and its mesh; ratios = peer / enbeam.", "",
           "| target error | enbeam total_s [s] (n) | enbeam warm [s] (n) | enbeam process [s] (n) | JAX+SciPy [s] (n) | CasADi [s] (n) | "
           "JAX / enbeam total_s | CasADi / enbeam total_s | JAX / enbeam warm | CasADi / enbeam warm | JAX / enbeam process | CasADi / enbeam process |",
           "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for E in TARGETS:
        et_, en = frontier(res, "enbeam_total", "enbeam", E)
        wt, wn = frontier(res, "enbeam_warm", "enbeam", E)
        ew, ewn = frontier(res, "enbeam_wall", "enbeam", E)
        jt, jn = frontier(res, "jax", "jax", E)
        ct, cn = frontier(res, "casadi", "casadi", E)

        def c(t, n):
            return "-" if t is None else f"{t:.3e} ({n})"

        def q(a, b):
            return "-" if a is None or b is None else f"{a / b:.1f}"
        out.append(f"| {E:.0e} | {c(et_, en)} | {c(wt, wn)} | {c(ew, ewn)} | {c(jt, jn)} | {c(ct, cn)} | {q(jt, et_)} | {q(ct, et_)} | "
                   f"{q(jt, wt)} | {q(ct, wt)} | {q(jt, ew)} | {q(ct, ew)} |")
    # per Newton iteration (same meshes): peers take more iterations (no adaptive load steps / predictor)
    per = {"jax": [], "casadi": []}
    for r in res["rows"]:
        ie = r.get("enbeam_iterations")
        if not ie or "enbeam_total_s" not in r:
            continue
        for k in per:
            if k + "_s" in r and r["iterations"].get(k):
                per[k].append((r[k + "_s"] / r["iterations"][k]) / (r.get("enbeam_warm_s", r["enbeam_total_s"]) / ie))
    if per["jax"] or per["casadi"]:
        out += ["", "Per Newton iteration (time / iterations, peer / enbeam warm (total_s where no warm figure), same mesh, all meshes): " + ", ".join(
            f"{name} {min(v):.1f} to {max(v):.1f} (median {np.median(v):.1f})" for name, v in (("JAX+SciPy", per["jax"]), ("CasADi", per["casadi"])) if v) + "."]
    return "\n".join(out)


def render(data):
    mach, results = data["machine"], data["results"]
    md = ["## Work-precision: enbeam vs JAX+SciPy vs CasADi", "",
          f"Command: `{data['cmd']}` (checks/peers/work_precision.py; peers checks/peers/jax_fe.py, casadi_fe.py, "
          f"shared discretisation fe_common.py; venv from checks/requirements-bench.txt). Not in CI.",
          f"Machine: nproc {mach['nproc']}, `{mach['cpu']}` (lscpu model name), python {mach['python']}, jax {mach['jax']}, "
          f"scipy {mach['scipy']}, casadi {mach['casadi']}, {mach['gcc']}. Measured {data['start']} to {data['end']}, load average "
          f"{data['load0']} at the start, {data['load1']} at the end (2 cores shared with other sessions). Plot: docs/work-precision.png.", ""]
    for res in results:
        md += [table(res), "", equal_error_table(res), ""]
    if results and results[0].get("compile"):
        c = results[0]["compile"]
        md += [f"CasADi build (once per field set, 3D): SX {c['sx_s']:.3f} s, codegen {c['codegen_s']:.3f} s, gcc -O3 "
               f"{c['gcc_s']:.2f} s; {c['n_instructions']} SX instructions per element (residual + sparse Jacobian, "
               f"{c['nnz_Ke']} non-zeros).", ""]
    return "\n".join(md)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--max-elements", type=int, default=4096)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--enbeam-repeat", type=int, default=20,
                    help="warm solves per enbeam process (`enbeam solve --repeat`); 0 = no warm figure")
    ap.add_argument("--budget", type=float, default=240.0, help="seconds per peer and scene")
    ap.add_argument("--process-meshes", default="16,256,4096")
    ap.add_argument("--process-repeat", type=int, default=3)
    ap.add_argument("--png", default=str(fc.ROOT / "docs" / "work-precision.png"))
    ap.add_argument("--append-md", default=None, help="append the section to this markdown file")
    ap.add_argument("--json", default=None)
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--from-json", default=None, help="re-render plot and section from a --json file (no runs)")
    a = ap.parse_args(argv)
    if a.from_json:
        data = json.loads(pathlib.Path(a.from_json).read_text())
        plot(data["results"], a.png)
        text = render(data)
        print(text)
        if a.append_md:
            with open(a.append_md, "a") as fh:
                fh.write("\n" + text + "\n")
        return 0
    a.process_meshes = [int(x) for x in a.process_meshes.split(",") if x]
    mach = machine()
    start = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    load0 = fc.loadavg()

    def log(s):
        print(s, flush=True)

    log(f"machine {mach}, load {load0}")
    results = [run_scene(lab, SCENES[lab], a, log) for lab in a.scenes.split(",")]
    load1 = fc.loadavg()
    end = time.strftime("%H:%M UTC", time.gmtime())
    plot(results, a.png)
    cmd = "checks/.venv-bench/bin/python checks/peers/work_precision.py " + " ".join(argv if argv is not None else sys.argv[1:])
    data = {"machine": mach, "results": results, "cmd": cmd, "start": start, "end": end, "load0": load0, "load1": load1}
    text = render(data)
    print(text)
    if a.json:
        pathlib.Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        pathlib.Path(a.json).write_text(json.dumps(data, indent=1, default=float))
    if a.append_md:
        with open(a.append_md, "a") as fh:
            fh.write("\n" + text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
