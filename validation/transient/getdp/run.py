#!/usr/bin/env python3
"""Mesh (geo.py) and run (getdp tr.pro) the prototype's 5 V step, plate held at 62.4 um; writes
OUT.csv (the comparison times: t_s, current_a, flux_linkage_wb, force_n), OUT.steps.csv (every
accepted step) and OUT.json (mesh, unknowns, steps, CPU of getdp).

usage: run.py OUT [--level L] [--reltol R] [--t-end-ms T] [--work DIR]
Needs gmsh (python3-gmsh) and getdp (Debian packages getdp, gmsh, python3-gmsh); the B-H table
bh.pro is written by validation/fem/getdp/bh.py (the reference curve = the library's S15C).
CPU: user + system time of getdp (/usr/bin/time), mesh generation not included.
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys

here = os.path.dirname(os.path.abspath(__file__))
ap = argparse.ArgumentParser()
ap.add_argument("out")
ap.add_argument("--level", type=float, default=0.0)
ap.add_argument("--reltol", type=float, default=1e-4)
ap.add_argument("--t-end-ms", type=float, default=5.0)
ap.add_argument("--work", default=None)
a = ap.parse_args()
work = a.work or f"/tmp/getdp_tr_{a.level}_{a.reltol}_{a.t_end_ms}"
os.makedirs(work, exist_ok=True)
shutil.copy(os.path.join(here, "tr.pro"), work)
subprocess.run([sys.executable, os.path.join(here, "..", "..", "fem", "getdp", "bh.py"),
                os.path.join(work, "bh.pro")], check=True)
m = subprocess.run([sys.executable, os.path.join(here, "geo.py"), os.path.join(work, "m.msh"),
                    "--level", str(a.level)], capture_output=True, text=True, check=True)
nodes = int(m.stdout.split()[1])
for f in os.listdir(work):
    if f.startswith("out_"):
        os.remove(os.path.join(work, f))
cmd = ["/usr/bin/time", "-v", "getdp", "tr.pro", "-msh", "m.msh", "-setnumber", "Tend",
       str(a.t_end_ms * 1e-3), "-setnumber", "RelTol", str(a.reltol), "-solve", "Tr"]
r = subprocess.run(cmd, cwd=work, capture_output=True, text=True)
log = r.stderr + r.stdout
open(os.path.join(work, "log.txt"), "w").write(log)
if r.returncode != 0:
    sys.exit("getdp failed: " + log[-2000:])


def tv(key):
    return re.search(re.escape(key) + r":\s*(\S+)", log).group(1)


cpu = float(tv("User time (seconds)")) + float(tv("System time (seconds)"))


def table(name):
    rows = {}
    for line in open(os.path.join(work, f"out_{name}.txt")):
        p = line.split()
        if len(p) >= 2:
            rows[float(p[0])] = float(p[-1])
    return rows


i, lam, fz = table("i"), table("lambda"), table("fz")
ts = sorted(i)
times = [1e-6, 2e-6, 5e-6, 1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 3e-4, 5e-4, 7e-4, 1e-3, 1.5e-3,
         2e-3, 3e-3, 4e-3, 5e-3]
with open(a.out + ".steps.csv", "w") as f:
    f.write("t_s,current_a,flux_linkage_wb,force_n\n")
    for t in ts:
        f.write(f"{t:.10e},{i[t]:.12e},{lam[t]:.12e},{-fz[t]:.12e}\n")
with open(a.out + ".csv", "w") as f:
    f.write("t_s,current_a,flux_linkage_wb,force_n\n")
    for tc in times:
        if tc > a.t_end_ms * 1e-3 * (1 + 1e-9):
            continue
        t = min(ts, key=lambda x: abs(x - tc))
        if abs(t - tc) > 1e-9 * tc:
            sys.exit(f"no step landed on {tc} s (closest {t})")
        f.write(f"{tc:.6e},{i[t]:.12e},{lam[t]:.12e},{-fz[t]:.12e}\n")
dofs = re.findall(r"System 2/2: (\d+) Dofs", log)
newton = len(re.findall(r"SolveJac\[A\]", log))
json.dump(dict(level=a.level, reltol=a.reltol, t_end_ms=a.t_end_ms, mesh_nodes=nodes,
               unknowns=int(dofs[0]) if dofs else None, accepted_steps=len(ts),
               newton_iterations=newton, cpu_s=cpu,
               max_rss_kb=int(tv("Maximum resident set size (kbytes)"))),
          open(a.out + ".json", "w"), indent=1)
print(open(a.out + ".json").read())
