#!/usr/bin/env python3
"""Before / after benchmark of two `enbeam` binaries, in one run, on one machine.

Usage (the final "after" run is this one command):

    python3 benches/before_after.py \
        --before /work/old-4bee28b/target/release/enbeam \
        --after  /work/main/target/release/enbeam [--repeat 3] [--out FILE.md]

Plain python3 (stdlib only). Both binaries (and the `examples/scaling` binaries next to them,
`<dir>/examples/scaling`) are copied to a temporary directory first, so a rebuild of a shared
target directory during the run cannot swap a binary under it.

What it runs, each case alternately before / after (order flipped on every repeat, so a
drift of the machine load hits both alike), one process per run, `--repeat` runs each
(median reported):

- the default scene (scenes/default.toml = the embedded default);
- static enhanced cantilevers, 3D and planar, at 20 / 10^3 / 10^4 / 10^5 elements;
- the long dynamic run: 3D cantilever, 16 elements, dt = 5e-4, 7000 steps, linear and
  enhanced (released from the static deflection under a tip force + torque);
- modal runs (scenes/modal.toml, and 100 Hermite elements in 3D);
- `examples/scaling` of both binaries with the same arguments: assembly ns/element and
  Newton iteration (assembly + LU) ns/element, the LU part as their difference, and the
  assembly per quadrature point (ns/element / Gauss points) against the point-kernel call;
- `examples/warm_default` of both trees (the file copied into the before tree and built
  there): the default scene solved repeatedly in one process, the first solve and the
  median warm repeat (`Solution::timings`), `--repeat` processes per side.

Scenes are written as TOML with keys both versions accept (the 4bee28b schema:
runtime/scene.rs at 4bee28b; main only added keys). The figures are the in-process timings of
`summary.json` (`timings` = setup_s, assembly_s, linear_s, total_s), the Newton iterations
(`newton.total_iterations`), and the answers: the tip `[u, v, w, gamma]` (static), the tip
history (dynamic), the frequencies (modal). "rel. diff" is the inf-norm relative difference
`max_i |a_i - b_i| / max_i |b_i|` (component-wise relative differences are meaningless for
components that are zero, e.g. w of a planar run; the frequencies, never zero, are compared
component-wise, `max_i |a_i - b_i| / |b_i|`), "same" means rel. diff <= 1e-10. A case where
either side did not converge is marked "n/a" (the tip is then the last converged state). The
process wall time (also the writing of fields.csv, beam.vtk, plot.png) is reported beside.
"""

import argparse
import datetime
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

SAME = 1e-10  # the issue's "same answers to 1e-10 relative"

SECTION = """[beam]
length = 1.0

[section]
E = 2.1e11
G = 8.1e10
rho = 7850.0
shape = "circle"
radius = 0.01
"""

# scenes/default.toml of 4bee28b (identical on main at the time of writing), comments dropped.
DEFAULT = SECTION + """
[mesh]
elements = 20
basis = "hermite"

[model]
theory = "enhanced"

[[bc]]
at = "start"
kind = "clamped"

[[load]]
at = "end"
force = [0.0, 0.0, -200.0]
moment = [100.0, 0.0, 0.0]

[analysis]
kind = "static"
steps = 2
tolerance = 1e-10
"""


def cantilever(n, three_d):
    """Static enhanced cantilever, one load step, tolerance 1e-10.

    3D: tip force [0, -200, -100] N + torque 50 N m (the loads of examples/scaling.rs; tip
    deflection ~4.5 % of L, twist ~0.05 rad). Planar: tip force [0, -200, 0] N (tip v ~4 %).
    """
    load = (
        "force = [0.0, -200.0, -100.0]\nmoment = [50.0, 0.0, 0.0]"
        if three_d
        else "force = [0.0, -200.0, 0.0]"
    )
    return SECTION + f"""
[mesh]
elements = {n}
basis = "hermite"

[model]
theory = "enhanced"
fields = "{'3d' if three_d else 'planar'}"

[[bc]]
at = "start"
kind = "clamped"

[[load]]
at = "end"
{load}

[analysis]
kind = "static"
steps = 1
tolerance = 1e-10
"""


def dynamic(theory):
    """The long dynamic run: 3D cantilever, 16 elements, dt = 5e-4, t_end = 3.5 (7000 steps),
    released at t = 0 from the static deflection under a tip force [0, -20, -10] N and a
    tip torque 2 N m (scenes/dynamic.toml of 4bee28b made 3D, 50 first-bending periods)."""
    return SECTION + f"""
[mesh]
elements = 16

[model]
theory = "{theory}"
fields = "3d"

[[bc]]
at = "start"
kind = "clamped"

[[load]]
at = "end"
force = [0.0, -20.0, -10.0]
moment = [2.0, 0.0, 0.0]

[analysis]
kind = "dynamic"
dt = 5e-4
t_end = 3.5
rho_inf = 0.9
initial = "static"
"""


# scenes/modal.toml of 4bee28b (identical on main at the time of writing).
MODAL = SECTION + """
[mesh]
elements = 30
basis = "bspline"
degree = 4

[model]
theory = "enhanced"
rotary_inertia = true

[[bc]]
at = "start"
kind = "clamped"

[analysis]
kind = "modal"
modes = 8
"""

MODAL_100 = SECTION + """
[mesh]
elements = 100
basis = "hermite"

[model]
theory = "enhanced"
fields = "3d"

[[bc]]
at = "start"
kind = "clamped"

[analysis]
kind = "modal"
modes = 8
"""


def cases():
    """(family, case, scene text, what is compared, skip-if-before-slower-than flag)."""
    out = [("Default scene", "scenes/default.toml (20 el., 3D, 2 load steps)", DEFAULT, "tip", False)]
    for three_d in (True, False):
        fam = "Static enhanced cantilever, " + ("3D" if three_d else "planar")
        for n in (20, 1000, 10_000, 100_000):
            out.append((fam, f"{n} elements", cantilever(n, three_d), "tip", n == 100_000))
    fam = "Long dynamic run (3D, 16 el., dt = 5e-4, 7000 steps)"
    for th in ("linear", "enhanced"):
        out.append((fam, th, dynamic(th), "history", False))
    out.append(("Modal", "scenes/modal.toml (30 B-spline p=4, 8 modes)", MODAL, "frequencies", False))
    out.append(("Modal", "100 Hermite el., 3D, 8 modes", MODAL_100, "frequencies", False))
    return out


def rel_diff(a, b, componentwise=False):
    """inf-norm relative difference of two flat lists (None if not comparable);
    `componentwise`: max_i |a_i - b_i| / |b_i| (frequencies: none is zero)."""
    if a is None or b is None or len(a) != len(b) or not a:
        return None
    if componentwise and all(y != 0.0 for y in b):
        return max(abs(x - y) / abs(y) for x, y in zip(a, b))
    scale = max(abs(x) for x in b)
    num = max(abs(x - y) for x, y in zip(a, b))
    if scale == 0.0:
        return 0.0 if num == 0.0 else float("inf")
    return num / scale


def answers(summary, what):
    if what == "tip":
        return list(summary.get("tip") or [])
    if what == "frequencies":
        return list(summary.get("frequencies") or [])
    flat = []
    for t_tip in summary.get("tip_history") or []:
        flat.extend(t_tip[1])
    return flat + list(summary.get("tip") or [])


def run_once(binary, scene_path, workdir, timeout):
    """One process: returns a dict with wall, rc, summary (or an error)."""
    out = tempfile.mkdtemp(dir=workdir)
    t0 = time.perf_counter()
    try:
        p = subprocess.run(
            [binary, "solve", scene_path, "--out", out],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        shutil.rmtree(out, ignore_errors=True)
        return {"timeout": True, "wall": time.perf_counter() - t0}
    wall = time.perf_counter() - t0
    res = {"timeout": False, "wall": wall, "rc": p.returncode}
    try:
        with open(os.path.join(out, "summary.json")) as f:
            res["summary"] = json.load(f)
    except (OSError, ValueError) as e:
        res["error"] = f"rc {p.returncode}: {e}; stderr: {p.stderr.decode(errors='replace')[-300:]}"
    shutil.rmtree(out, ignore_errors=True)
    return res


def med(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def fmt(x, spec=".3e"):
    return "-" if x is None else format(x, spec)


def speedup(b, a):
    if b is None or a is None or a <= 0.0:
        return "-"
    return f"**{b / a:.2f}x**"


def git_label(binary):
    """`<short rev>[+dirty]` of the repository the binary was built in (best effort)."""
    d = os.path.dirname(os.path.abspath(binary))
    try:
        top = subprocess.run(["git", "-C", d, "rev-parse", "--show-toplevel"], capture_output=True, text=True, check=True).stdout.strip()
        rev = subprocess.run(["git", "-C", top, "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", top, "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True).stdout.strip()
        return f"{rev}{' + uncommitted changes' if dirty else ''} ({top})"
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def machine(label):
    lines = [f"- {label}: {datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M:%S UTC')}, "
             f"load average {' / '.join(f'{x:.2f}' for x in os.getloadavg())} (1 / 5 / 15 min)"]
    return lines


def machine_header():
    model = "unknown"
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name"):
                model = line.split(":", 1)[1].strip()
    except OSError:
        pass
    try:
        rustc = subprocess.run(["rustc", "--version"], capture_output=True, text=True).stdout.strip()
    except OSError:
        rustc = "rustc: not found"
    return [
        f"- machine: {os.cpu_count()} CPUs (nproc), {model}, {platform.system()} {platform.release()}, {rustc}",
    ]


def scaling_rows(binary, args, timeout):
    """Runs examples/scaling and returns {elements: {column: value}} from its table."""
    p = subprocess.run([binary] + args, capture_output=True, text=True, timeout=timeout)
    if p.returncode != 0:
        raise RuntimeError(f"{binary} {' '.join(args)}: rc {p.returncode}: {p.stderr[-300:]}")
    header = None
    rows = {}
    for line in p.stdout.splitlines():
        if not line.startswith("|") or line.startswith("|---"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if header is None:
            header = cells
            continue
        row = dict(zip(header, cells))
        try:
            rows[int(row["elements"])] = row
        except (KeyError, ValueError):
            pass
    return rows


def num(row, key):
    try:
        return float(row[key])
    except (KeyError, TypeError, ValueError):
        return None


def kernel_ns(repo, timeout):
    """`ENBEAM_BENCH_MIN=1 cargo bench [--features bench] --bench kernels` in `repo` (or, if `repo` is a file, that
    already built bench executable, `target/release/deps/kernels-<hash>`): ns per call of the
    enhanced 3D static stress + tangent, in cache (1e3 points), direct fn and through
    `&dyn PointKernel`."""
    env = dict(os.environ, ENBEAM_BENCH_MIN="1")
    if os.path.isfile(repo):
        p = subprocess.run([repo, "--bench"], capture_output=True, text=True, env=env, timeout=timeout)
    else:
        if os.path.abspath(repo) != os.path.abspath(os.path.join(os.path.dirname(__file__), "..")):
            env.setdefault("CARGO_TARGET_DIR", os.path.join(repo, "target"))
        # The benches need the feature `bench` from session 10 on (criterion is optional);
        # older commits have no such feature and build their benches without it.
        manifest = open(os.path.join(repo, "Cargo.toml")).read()
        feature = ["--features", "bench"] if re.search(r'^bench\s*=', manifest, re.M) else []
        p = subprocess.run(["nice", "cargo", "bench", *feature, "--bench", "kernels"], cwd=repo,
                           capture_output=True, text=True, env=env, timeout=timeout)
    found = {}
    for line in p.stdout.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 4 and cells[0] == "enhanced_3d_static" and cells[1] in ("stress_tangent (direct fn)", "stress_tangent (dyn)"):
            try:
                found[cells[1]] = float(cells[2])
            except ValueError:
                pass
    if not found:
        found["error"] = f"no kernel figure in the output (rc {p.returncode}): {p.stderr[-200:]!r}"
    return found


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", required=True, help="enbeam binary of the 'before' commit")
    ap.add_argument("--after", required=True, help="enbeam binary of the 'after' build")
    ap.add_argument("--before-label", default=None)
    ap.add_argument("--after-label", default=None)
    ap.add_argument("--repeat", type=int, default=3, help="runs per case and side (median)")
    ap.add_argument("--max-before-s", type=float, default=60.0,
                    help="10^5-element cases: skipped if one 'before' process takes longer (it is killed)")
    ap.add_argument("--big-repeat", type=int, default=1,
                    help="runs per side of the 10^5-element cases (tens of seconds each at 4bee28b)")
    ap.add_argument("--only", default=None, help="only cases whose family or name contains this")
    ap.add_argument("--no-solves", action="store_true", help="only the scaling / kernel tables")
    ap.add_argument("--no-scaling", action="store_true", help="skip examples/scaling")
    ap.add_argument("--no-warm", action="store_true", help="skip examples/warm_default")
    ap.add_argument("--warm-repeats", type=int, default=300, help="solves per examples/warm_default process")
    ap.add_argument("--scaling-max", type=int, default=100_000, help="max elements for examples/scaling")
    ap.add_argument("--before-scaling", default=None, help="default: <dir of --before>/examples/scaling")
    ap.add_argument("--after-scaling", default=None, help="default: <dir of --after>/examples/scaling")
    ap.add_argument("--gauss", type=int, default=4, help="Gauss points per element of the scaling run (Hermite default 4)")
    ap.add_argument("--kernel-bench-before", default=None, metavar="REPO",
                    help="run `ENBEAM_BENCH_MIN=1 cargo bench --bench kernels` in REPO (or run this built "
                         "bench executable) for the before kernel ns")
    ap.add_argument("--kernel-bench-after", default=None, metavar="REPO", help="same, for the after kernel ns")
    ap.add_argument("--kernel-ns-before", type=float, default=None, help="ns per kernel call (dyn), if not benched")
    ap.add_argument("--kernel-ns-after", type=float, default=None, help="ns per kernel call (dyn), if not benched")
    ap.add_argument("--out", default=None, help="also write the markdown here")
    a = ap.parse_args()

    lines = []

    def emit(s=""):
        print(s, flush=True)
        lines.append(s)

    work = tempfile.mkdtemp(prefix="enbeam_before_after_")
    bins = {}
    labels = {"before": a.before_label or git_label(a.before), "after": a.after_label or git_label(a.after)}
    for side, b, sc in (("before", a.before, a.before_scaling), ("after", a.after, a.after_scaling)):
        d = os.path.join(work, side)
        os.makedirs(d)
        bins[side] = shutil.copy2(b, os.path.join(d, "enbeam"))
        sc = sc or os.path.join(os.path.dirname(os.path.abspath(b)), "examples", "scaling")
        bins[side + "_scaling"] = shutil.copy2(sc, os.path.join(d, "scaling")) if os.path.exists(sc) else None
        wd = os.path.join(os.path.dirname(os.path.abspath(b)), "examples", "warm_default")
        bins[side + "_warm"] = shutil.copy2(wd, os.path.join(d, "warm_default")) if os.path.exists(wd) else None
        mt = datetime.datetime.fromtimestamp(os.path.getmtime(b), datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        labels[side] += f"; binary {os.path.abspath(b)} built {mt}"

    emit("# enbeam before / after")
    emit()
    emit("Command: `python3 benches/before_after.py " + " ".join(sys.argv[1:]) + "`")
    emit()
    for s in machine_header():
        emit(s)
    emit(f"- before: {labels['before']}")
    emit(f"- after: {labels['after']}")
    emit(f"- repeats: {a.repeat} per case and side ({a.big_repeat} for 10^5 elements), alternating "
         "(median); one process per run; one untimed warm-up process per binary first")
    for s in machine("start"):
        emit(s)
    emit()

    if not a.no_solves:
        solve_tables(a, bins, work, emit)
    if not a.no_warm:
        warm_table(a, bins, emit)
    if not a.no_scaling:
        scaling_tables(a, bins, emit)

    for s in machine("end"):
        emit(s)
    shutil.rmtree(work, ignore_errors=True)
    if a.out:
        with open(a.out, "w") as f:
            f.write("\n".join(lines) + "\n")


def solve_tables(a, bins, work, emit):
    emit("## End-to-end solves (in-process `summary.json` timings, seconds)")
    emit()
    emit("Speed-up = before total_s / after total_s (medians). asm = assembly_s, lin = linear_s "
         "(the LU); iterations = Newton iterations in all (all load / time steps); rel. diff = "
         "inf-norm relative difference of the answers (static: tip [u, v, w, gamma]; dynamic: "
         "the tip history as written, ~1000 samples, and the final tip; modal: the frequencies, "
         "max_i |a_i - b_i| / |b_i|); "
         f"same = rel. diff <= {SAME:g}; wall = process wall time (writes fields.csv, beam.vtk, plot.png too).")
    # One untimed warm-up process per binary (page cache, CPU frequency): the first process of
    # a run was measured 3x slower than the same binary's next one.
    warm = os.path.join(work, "warmup.toml")
    with open(warm, "w") as f:
        f.write(DEFAULT)
    for side in ("before", "after"):
        run_once(bins[side], warm, work, 600.0)
    family = None
    for fam, name, text, what, big in cases():
        if a.only and a.only not in fam and a.only not in name:
            continue
        if fam != family:
            family = fam
            emit()
            emit(f"### {fam}")
            emit()
            emit("| case | before total_s | after total_s | speed-up | before asm / lin | after asm / lin "
                 "| iterations before / after | rel. diff | same | wall before / after [s] |")
            emit("|---|---|---|---|---|---|---|---|---|---|")
        path = os.path.join(work, re.sub(r"[^A-Za-z0-9]+", "_", fam + "_" + name) + ".toml")
        with open(path, "w") as f:
            f.write(text)
        runs = {"before": [], "after": []}
        skipped = None
        for r in range(a.big_repeat if big else a.repeat):
            order = ("before", "after") if r % 2 == 0 else ("after", "before")
            for side in order:
                timeout = a.max_before_s if (big and side == "before") else 3600.0
                res = run_once(bins[side], path, work, timeout)
                if res["timeout"]:
                    skipped = f"skipped: one 'before' process took > {a.max_before_s:g} s (killed)"
                    break
                runs[side].append(res)
            if skipped:
                break
        if skipped:
            # The after side alone, once, so the row still shows what after takes.
            res = run_once(bins["after"], path, work, 3600.0)
            t = ((res.get("summary") or {}).get("timings") or {})
            tot = t.get("total_s")
            its = ((res.get("summary") or {}).get("newton") or {}).get("total_iterations")
            conv = (res.get("summary") or {}).get("converged")
            sp = f"> {a.max_before_s / tot:.2f}x" if tot else "-"
            emit(f"| {name} | > {a.max_before_s:g} ({skipped}) | {fmt(tot)} | {sp} | - | "
                 f"{fmt(t.get('assembly_s'))} / {fmt(t.get('linear_s'))} | - / {its} (after converged: {conv}) "
                 f"| - | - | - / {fmt(res.get('wall'), '.3f')} |")
            continue
        row = summarize(runs, what)
        emit(f"| {name} | {row}")


def summarize(runs, what):
    stats = {}
    for side in ("before", "after"):
        ok = [r for r in runs[side] if "summary" in r]
        errs = [r["error"] for r in runs[side] if "error" in r]
        if not ok:
            return f"{side}: no summary ({'; '.join(errs)[:200]}) | | | | | | | | |"
        t = [r["summary"].get("timings") or {} for r in ok]
        s = ok[0]["summary"]
        stats[side] = {
            "total": med([x.get("total_s") for x in t]),
            "asm": med([x.get("assembly_s") for x in t]),
            "lin": med([x.get("linear_s") for x in t]),
            "wall": med([r["wall"] for r in ok]),
            "its": (s.get("newton") or {}).get("total_iterations"),
            "conv": all(r["summary"].get("converged") for r in ok),
            "ans": answers(s, what),
            "rc": {r["rc"] for r in ok},
        }
    b, f = stats["before"], stats["after"]
    d = rel_diff(f["ans"], b["ans"], componentwise=(what == "frequencies"))
    same = "-" if d is None else ("yes" if d <= SAME else "**no**")
    conv = ""
    if not (b["conv"] and f["conv"]):
        conv = f" (converged: {b['conv']} / {f['conv']})"
        same = "n/a: not converged"
    return (f"{fmt(b['total'])} | {fmt(f['total'])} | {speedup(b['total'], f['total'])} | "
            f"{fmt(b['asm'])} / {fmt(b['lin'])} | {fmt(f['asm'])} / {fmt(f['lin'])} | "
            f"{b['its']} / {f['its']}{conv} | {fmt(d, '.1e')} | {same} | {fmt(b['wall'], '.3f')} / {fmt(f['wall'], '.3f')} |")


WARM_RE = re.compile(r"total ([0-9.]+) us \(setup ([0-9.]+), assembly ([0-9.]+), linear ([0-9.]+)\)")


def warm_table(a, bins, emit):
    """The default scene solved repeatedly in one process (examples/warm_default of both
    trees): the first solve of the process and the median of the warm repeats."""
    emit()
    emit("## Default scene in-process, first solve and warm repeats (`examples/warm_default`)")
    emit()
    if not bins.get("before_warm") or not bins.get("after_warm"):
        emit("examples/warm_default binary missing (copy examples/warm_default.rs into both trees and "
             "`cargo build --release --example warm_default`): table skipped.")
        return
    res = {"before": [], "after": []}
    for r in range(a.repeat):
        order = ("before", "after") if r % 2 == 0 else ("after", "before")
        for side in order:
            out = subprocess.run([bins[side + "_warm"], str(a.warm_repeats)], capture_output=True,
                                 text=True, timeout=600).stdout
            rows = [tuple(float(x) for x in m.groups()) for m in WARM_RE.finditer(out)]
            if len(rows) == 2:
                res[side].append(rows)
    if not res["before"] or not res["after"]:
        emit("examples/warm_default printed no timings: table skipped.")
        return
    emit(f"{a.repeat} processes per side, alternating, {a.warm_repeats} solves each after the first; "
         "medians over the processes of: the process's first solve, and the median of its warm "
         "repeats (microseconds, `Solution::timings`, the figures of summary.json).")
    emit()
    emit("| solve | before total [us] | after total [us] | speed-up | before setup / asm / lin | after setup / asm / lin |")
    emit("|---|---|---|---|---|---|")
    for i, what in ((0, "first solve of a process"), (1, "warm repeat (median)")):
        b = [med([r[i][k] for r in res["before"]]) for k in range(4)]
        f = [med([r[i][k] for r in res["after"]]) for k in range(4)]
        emit(f"| {what} | {b[0]:.1f} | {f[0]:.1f} | {speedup(b[0], f[0])} | "
             f"{b[1]:.1f} / {b[2]:.1f} / {b[3]:.1f} | {f[1]:.1f} / {f[2]:.1f} / {f[3]:.1f} |")


def scaling_tables(a, bins, emit):
    emit()
    emit("## Assembly and Newton iteration per element (`examples/scaling`)")
    emit()
    if not bins.get("before_scaling") or not bins.get("after_scaling"):
        emit("examples/scaling binary missing (build it with `cargo build --release --example scaling` "
             "in both trees, or pass --before-scaling / --after-scaling): table skipped.")
        emit()
        return
    kns = {"before": a.kernel_ns_before, "after": a.kernel_ns_after}
    ksrc = {"before": "--kernel-ns-before" if a.kernel_ns_before else None,
            "after": "--kernel-ns-after" if a.kernel_ns_after else None}
    kdirect = {"before": None, "after": None}
    for side, repo in (("before", a.kernel_bench_before), ("after", a.kernel_bench_after)):
        if repo:
            try:
                k = kernel_ns(repo, 3600)
                if "error" in k:
                    ksrc[side] = f"kernel bench in {repo} failed: {k['error']}"
                elif "stress_tangent (dyn)" in k:
                    kns[side] = k["stress_tangent (dyn)"]
                    kdirect[side] = k.get("stress_tangent (direct fn)")
                    how = (f"`ENBEAM_BENCH_MIN=1 {repo} --bench`" if os.path.isfile(repo)
                           else f"`ENBEAM_BENCH_MIN=1 cargo bench --bench kernels` in {repo}")
                    ksrc[side] = (f"{how}: "
                                  f"dyn {k['stress_tangent (dyn)']:.2f} ns, direct fn "
                                  f"{k.get('stress_tangent (direct fn)', float('nan')):.2f} ns (1e3 points, min)")
            except (OSError, subprocess.SubprocessError) as e:
                ksrc[side] = f"kernel bench failed: {e}"
    for mode in ("3d", "planar"):
        args = [str(a.scaling_max), mode]
        rows = {"before": [], "after": []}
        for r in range(a.repeat):
            order = ("before", "after") if r % 2 == 0 else ("after", "before")
            for side in order:
                rows[side].append(scaling_rows(bins[side + "_scaling"], args, 3600))
        emit(f"### `scaling {' '.join(args)}` (enhanced {mode}, tip force{' + torque' if mode == '3d' else ''}, q = 1e-3 uniform)")
        emit()
        emit("ns/el = ns per element of one residual + tangent assembly; per point = ns/el / "
             f"{a.gauss} Gauss points; Newton it. = assembly + equilibrated sparse LU + solve, ns per "
             "element; LU = Newton it. - assembly (two separately timed figures: noise can make it "
             "negative on small meshes); full solve from the example (one load step, "
             "tolerance 1e-8); medians over the repeats.")
        emit()
        emit("| elements | asm ns/el before | after | speed-up | per point before / after [ns] "
             "| Newton it. ns/el before | after | speed-up | LU ns/el before / after | full solve [s] before / after | iterations before / after |")
        emit("|---|---|---|---|---|---|---|---|---|---|---|")
        ns = sorted(set().union(*[set(x) for x in rows["before"] + rows["after"]]))
        last = {}
        per_point = {}
        for n in ns:
            v = {}
            for side in ("before", "after"):
                rs = [x[n] for x in rows[side] if n in x]
                v[side] = {
                    "asm": med([num(x, "ns/element") for x in rs]),
                    "it": med([num(x, "ns/element/iteration") for x in rs]),
                    "full": med([num(x, "full solve [s]") for x in rs]),
                    "its": rs[0].get("iterations", "-") if rs else "-",
                }
                lu = None
                if v[side]["asm"] is not None and v[side]["it"] is not None:
                    lu = v[side]["it"] - v[side]["asm"]
                v[side]["lu"] = lu
            b, f = v["before"], v["after"]
            pp = [x["asm"] / a.gauss if x["asm"] is not None else None for x in (b, f)]
            last = {"before": pp[0], "after": pp[1], "n": n}
            per_point.setdefault("before", []).append((n, pp[0]))
            per_point.setdefault("after", []).append((n, pp[1]))
            emit(f"| {n} | {fmt(b['asm'], '.0f')} | {fmt(f['asm'], '.0f')} | {speedup(b['asm'], f['asm'])} | "
                 f"{fmt(pp[0], '.1f')} / {fmt(pp[1], '.1f')} | {fmt(b['it'], '.0f')} | {fmt(f['it'], '.0f')} | "
                 f"{speedup(b['it'], f['it'])} | {fmt(b['lu'], '.0f')} / {fmt(f['lu'], '.0f')} | "
                 f"{fmt(b['full'])} / {fmt(f['full'])} | {b['its']} / {f['its']} |")
        emit()
        if mode == "3d" and last:
            for side in ("before", "after"):
                if kns[side] and last[side] is not None:
                    each = ", ".join(f"{n}: {x / kns[side]:.1f}x" for n, x in per_point[side] if x is not None)
                    emit(f"- {side}: assembly per quadrature point / kernel call, by elements: {each}; at {last['n']} "
                         f"elements {last[side]:.1f} ns = **{last[side] / kns[side]:.1f}x** the point-kernel call ({kns[side]:.2f} ns, "
                         f"enhanced_3d_static stress_tangent via `&dyn PointKernel`"
                         + (f"; {last[side] / kdirect[side]:.1f}x the direct-fn call {kdirect[side]:.2f} ns" if kdirect[side] else "")
                         + f"; source: {ksrc[side]}); goal <= 8x")
                else:
                    emit(f"- {side}: kernel-call ns not known ({ksrc[side] or 'not given'}; pass "
                         f"--kernel-bench-{side} REPO|EXE or --kernel-ns-{side} NS): ratio not computed")
            emit()


if __name__ == "__main__":
    main()
