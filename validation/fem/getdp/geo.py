#!/usr/bin/env python3
"""Gmsh geometry of geometries/reference.toml (r-z half plane, x = r, y = z, metres).

usage: geo.py GAP_UM OUT.msh [--scale S] [--outer MM]
Physical surfaces: 1 air, 2 shaft, 3 stator, 4 coil, 5 plate; physical line 10 = outer
boundary (r = R, z = +-R), 11 = axis r = 0.
Sizes (scale 1): 0.025 mm on every device edge, 0.25 mm in the device box, gap/4 across the gap,
6 mm far air; all multiplied by --scale.
"""
import sys, argparse
import gmsh

ap = argparse.ArgumentParser()
ap.add_argument("gap_um", type=float)
ap.add_argument("out")
ap.add_argument("--scale", type=float, default=1.0)
ap.add_argument("--outer", type=float, default=60.0)
a = ap.parse_args()
mm = 1e-3
g = a.gap_um * 1e-3  # mm
s = a.scale

gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
gmsh.model.add("reference")
occ = gmsh.model.occ
def rect(r0, r1, z0, z1):
    return occ.addRectangle(r0 * mm, z0 * mm, 0, (r1 - r0) * mm, (z1 - z0) * mm)
shaft = rect(0.0, 1.0, -1.0, 5.0 + g)
poly = [(1.2, 0.0), (7.5, 0.0), (7.5, 3.0), (6.0, 3.0), (6.0, 0.8), (3.0, 0.8), (3.0, 3.0), (1.2, 3.0)]
pts = [occ.addPoint(r * mm, z * mm, 0) for r, z in poly]
lines = [occ.addLine(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]
stator = occ.addPlaneSurface([occ.addCurveLoop(lines)])
coil = rect(3.2, 5.8, 1.0, 2.9)
plate = rect(1.0, 7.5, 3.0 + g, 3.8 + g)
R = a.outer
box = rect(0.0, R, -R, R)
out, omap = occ.fragment([(2, box)], [(2, shaft), (2, stator), (2, coil), (2, plate)])
occ.synchronize()
# omap[0] = pieces of box, omap[1..4] = shaft, stator, coil, plate
dev = {}
for name, i in (("shaft", 1), ("stator", 2), ("coil", 3), ("plate", 4)):
    dev[name] = [t for d, t in omap[i]]
devtags = set(t for v in dev.values() for t in v)
air = [t for d, t in omap[0] if t not in devtags]
for tag, (name, tags) in enumerate([("air", air), ("shaft", dev["shaft"]), ("stator", dev["stator"]),
                                     ("coil", dev["coil"]), ("plate", dev["plate"])], start=1):
    gmsh.model.addPhysicalGroup(2, tags, tag, name)
outer, axis, inner = [], [], []
for d, c in gmsh.model.getEntities(1):
    x0, y0, _, x1, y1, _ = gmsh.model.getBoundingBox(1, c)
    eps = 1e-6
    if abs(x0) < eps and abs(x1) < eps:
        axis.append(c)
    elif abs(x0 - R * mm) < eps and abs(x1 - R * mm) < eps or abs(abs(y0) - R * mm) < eps and abs(abs(y1) - R * mm) < eps:
        outer.append(c)
    else:
        inner.append(c)
gmsh.model.addPhysicalGroup(1, outer, 10, "outer")
gmsh.model.addPhysicalGroup(1, axis, 11, "axis")
# the axis segment of the shaft is a device edge too (refine it like the others)
devcurves = inner + [c for c in axis if gmsh.model.getBoundingBox(1, c)[4] <= (5.0 + g) * mm + 1e-6
                     and gmsh.model.getBoundingBox(1, c)[1] >= -1.0 * mm - 1e-6]
f = gmsh.model.mesh.field
fd = f.add("Distance"); f.setNumbers(fd, "CurvesList", devcurves); f.setNumber(fd, "Sampling", 400)
ft = f.add("Threshold"); f.setNumber(ft, "InField", fd)
hf, hd, hfar = 0.025 * s * mm, 0.25 * s * mm, 6.0 * s * mm
f.setNumber(ft, "SizeMin", hf); f.setNumber(ft, "SizeMax", hfar)
f.setNumber(ft, "DistMin", 0.0); f.setNumber(ft, "DistMax", (hfar - hf) / 0.25)  # ~ growth 1.25
fb = f.add("Box")  # device box
f.setNumber(fb, "VIn", hd); f.setNumber(fb, "VOut", hfar)
f.setNumber(fb, "XMin", 0); f.setNumber(fb, "XMax", 8.0 * mm)
f.setNumber(fb, "YMin", -1.5 * mm); f.setNumber(fb, "YMax", (5.5 + g) * mm)
fg = f.add("Box")  # the gap: 4 layers at scale 1
f.setNumber(fg, "VIn", g * mm / 4 * s); f.setNumber(fg, "VOut", hfar)
f.setNumber(fg, "XMin", 1.0 * mm); f.setNumber(fg, "XMax", 7.5 * mm)
f.setNumber(fg, "YMin", 3.0 * mm); f.setNumber(fg, "YMax", (3.0 + g) * mm)
f.setNumber(fg, "Thickness", 0.2 * mm)
fm = f.add("Min"); f.setNumbers(fm, "FieldsList", [ft, fb, fg])
f.setAsBackgroundMesh(fm)
gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
gmsh.option.setNumber("Mesh.Algorithm", 6)
gmsh.model.mesh.generate(2)
gmsh.option.setNumber("Mesh.MshFileVersion", 2.2)
gmsh.write(a.out)
n = len(gmsh.model.mesh.getNodes()[0])
print(f"nodes {n}")
gmsh.finalize()
