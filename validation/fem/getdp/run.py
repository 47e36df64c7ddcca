#!/usr/bin/env python3
"""Mesh (geo.py) and solve (getdp axi.pro) one case; prints one JSON line.

usage: run.py GAP_UM CURRENT_A NL SCALE [--order 1|2] [--outer MM] [--work DIR]
NL = 0: reference-linear.toml (mu_r 1000); NL = 1: reference.toml (B-H table, bh.pro).
Timing: /usr/bin/time -v around getdp (mesh generation not included).
"""
import argparse, json, os, re, shutil, subprocess, sys
here = os.path.dirname(os.path.abspath(__file__))
ap = argparse.ArgumentParser()
ap.add_argument("gap_um", type=float); ap.add_argument("current", type=float)
ap.add_argument("nl", type=int); ap.add_argument("scale", type=float)
ap.add_argument("--order", type=int, default=2); ap.add_argument("--outer", type=float, default=60.0)
ap.add_argument("--work", default=None)
a = ap.parse_args()
work = a.work or f"/tmp/getdp_{a.gap_um}_{a.current}_{a.nl}_{a.scale}_{a.order}_{a.outer}"
os.makedirs(work, exist_ok=True)
for f in ("axi.pro", "bh.pro"):
    shutil.copy(os.path.join(here, f), work)
m = subprocess.run([sys.executable, os.path.join(here, "geo.py"), str(a.gap_um), os.path.join(work, "m.msh"),
                    "--scale", str(a.scale), "--outer", str(a.outer)], capture_output=True, text=True, check=True)
nodes = int(m.stdout.split()[-1])
for f in os.listdir(work):
    if f.startswith("out_"):
        os.remove(os.path.join(work, f))
cmd = ["/usr/bin/time", "-v", "getdp", "axi.pro", "-msh", "m.msh", "-setnumber", "Icoil", str(a.current),
       "-setnumber", "NL", str(a.nl), "-setnumber", "P", str(a.order), "-solve", "MagSta", "-pos", "Post"]
r = subprocess.run(cmd, cwd=work, capture_output=True, text=True)
err = r.stderr + r.stdout
def tv(key):
    return re.search(re.escape(key) + r":\s*(\S+)", err).group(1)
wall = tv("Elapsed (wall clock) time (h:mm:ss or m:ss)")
ws = sum(float(x) * 60 ** i for i, x in enumerate(reversed(wall.split(":"))))
cpu = float(tv("User time (seconds)")) + float(tv("System time (seconds)"))
def val(name):
    return float(open(os.path.join(work, f"out_{name}.txt")).read().split()[-1])
it = re.findall(r"IterativeLoop converged \((\d+) iterations", err)
ndof = re.findall(r"N: (\d+)", err)
print(json.dumps(dict(gap_um=a.gap_um, current_a=a.current, nl=a.nl, scale=a.scale, order=a.order,
                      outer_mm=a.outer, nodes=nodes, dofs_A=int(ndof[0]) if ndof else None,
                      newton=int(it[0]) if it else None, force_n=-val("fz"), lambda_wb=val("lambda"),
                      half_j_a=val("jia"), wall_s=ws, cpu_s=cpu,
                      max_rss_kb=int(tv("Maximum resident set size (kbytes)")))))
