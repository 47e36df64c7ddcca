#!/usr/bin/env python3
"""The 5-current sweep at 10 um on geometries/reference.toml: stiffact's true error and CPU
against GetDP's, at equal accuracy (validation/fem.md section 13).

The GetDP model is ../shared/getdp (Gmsh + GetDP, P2, level L halves every size per level),
copied to a temporary folder and given the nu(|B|^2), w(|B|^2) tables of stiffact's B-H rule
(src/materials/bh.rs: PCHIP of H(B), Fritsch-Butland slopes, mu0 tail), so that both solve the
same material model; the shared model's own tables interpolate B(H) instead, a curve up to
0.9 % apart in nu between the table points (1.4-1.6 T). GetDP's force is its virtual work
(the stored energy's derivative at fixed potentials, "fixed" in tools/case.py), as stiffact's.

Usage (from the project root, release binary built):
    python3 validation/fem/sweep_accuracy/run.py [--levels 0,1,2] [--tolerances file,2e-4,1e-4]
Prints, per run, CPU s, size and the largest relative difference of force and flux linkage
to the finest GetDP level, and that level's own change from the level before.
"""
import argparse, json, os, resource, shutil, subprocess, sys, tempfile

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
SHARED = os.path.abspath(os.path.join(ROOT, "..", "shared", "getdp"))
CURRENTS = [0.05, 0.1, 0.15, 0.3, 0.6]


def h_of_b():
    """stiffact's H(B) and its slope at B = 0 (validation/fem/getdp/bh.py)."""
    sys.path.insert(0, os.path.join(ROOT, "validation", "fem", "getdp"))
    import bh
    return bh.hb, bh.NU0


def write_tables(path):
    """GetDP's tables in s = |B|^2 on the shared model's grid (linear interpolation in s)."""
    import numpy as np
    hb, nu0 = h_of_b()
    b = np.concatenate([np.linspace(0.0, 2.6, 1301), np.linspace(2.6, 4.0, 281)[1:],
                        np.linspace(4.0, 10.0, 121)[1:]])
    hh = np.array([hb(x) for x in b])
    nu = np.empty_like(b)
    nu[1:] = hh[1:] / b[1:]
    nu[0] = nu0
    bf = np.linspace(0.0, b[-1], 400001)
    hf = np.array([hb(x) for x in bf])
    wf = np.concatenate([[0.0], np.cumsum(0.5 * (hf[1:] + hf[:-1]) * np.diff(bf))])
    w = np.interp(b, bf, wf)
    fmt = lambda xs, ys: ",\n  ".join("%.12e, %.12e" % (x, y) for x, y in zip(xs, ys))
    with open(path, "w") as f:
        f.write("// stiffact's H(B) rule (validation/fem/sweep_accuracy/run.py)\n")
        f.write("nu_b2_list = {\n  %s\n};\n" % fmt(b * b, nu))
        f.write("w_b2_list = {\n  %s\n};\n" % fmt(b * b, w))


def cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def getdp_runs(levels):
    model = tempfile.mkdtemp(prefix="getdp_hb_")
    shutil.copytree(SHARED, model, dirs_exist_ok=True, ignore=shutil.ignore_patterns("work"))
    write_tables(os.path.join(model, "bh_pchip.pro"))
    sys.path.insert(0, os.path.join(model, "tools"))
    import case
    out = {}
    for lev in levels:
        work = tempfile.mkdtemp(prefix="getdp_l%d_" % lev)
        msh, _, _, _ = case.make_mesh(10, lev, workdir=work)
        c0 = cpu()
        res = case.run_sweep(msh, CURRENTS, True, "sweep", 10, order=2, vw="fixed", workdir=work)
        out[lev] = dict(cpu=cpu() - c0, size=res[0]["ndof"], F=[r["Fz_vw_N"] for r in res],
                        lam=[r["lambda_Wbt"] for r in res])
    return out


def stiffact_run(binary, tol):
    args = [binary, "sweep", "geometries/reference.toml", "--gaps-um", "10",
            "--currents-a", ",".join(map(str, CURRENTS)), "--json"]
    if tol != "file":
        args += ["--tolerance", tol]
    c0 = cpu()
    p = subprocess.run(args, capture_output=True, text=True, cwd=ROOT, check=True)
    t = cpu() - c0
    pts = json.loads(p.stdout)["points"]
    return dict(cpu=t, size=pts[0]["unknowns"], F=[q["force_n"] for q in pts],
                lam=[q["flux_linkage_wb"] for q in pts],
                bound=max(max(q["estimated_error"]["force_bound_rel"],
                              q["estimated_error"]["flux_linkage_bound_rel"]) for q in pts))


def worst(run, ref):
    return (max(abs(a / b - 1) for a, b in zip(run["F"], ref["F"])),
            max(abs(a / b - 1) for a, b in zip(run["lam"], ref["lam"])))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--levels", default="0,1,2")
    ap.add_argument("--tolerances", default="file,2e-4,1e-4")
    ap.add_argument("--bin", default=os.path.join(ROOT, "target", "release", "stiffact"))
    a = ap.parse_args()
    levels = [int(x) for x in a.levels.split(",")]
    g = getdp_runs(levels)
    ref = g[levels[-1]]
    print("reference: GetDP level %d (%d unknowns)" % (levels[-1], ref["size"]))
    print("| run | unknowns | CPU s | force | flux linkage | largest bound |")
    print("|---|---|---|---|---|---|")
    for k, lev in enumerate(levels):
        r = g[lev]
        if k + 1 < len(levels):
            f, l = worst(r, ref)
            print("| GetDP level %d | %d | %.1f | %.1e | %.1e | - |" % (lev, r["size"], r["cpu"], f, l))
        elif k > 0:
            f, l = worst(g[levels[k - 1]], r)
            print("| GetDP level %d (reference; its change from level %d: %.1e / %.1e) | %d | %.1f"
                  " | - | - | - |" % (lev, levels[k - 1], f, l, r["size"], r["cpu"]))
    for tol in a.tolerances.split(","):
        r = stiffact_run(a.bin, tol)
        f, l = worst(r, ref)
        print("| stiffact --tolerance %s | %d | %.2f | %.1e | %.1e | %.1e |"
              % (tol, r["size"], r["cpu"], f, l, r["bound"]))


if __name__ == "__main__":
    main()
