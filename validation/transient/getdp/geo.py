#!/usr/bin/env python3
"""Gmsh mesh of geometries/prototype.toml for the eddy-current transient (r-z half plane,
x = r, y = z, metres), with a structured skin-layer mesh in the steel.

usage: geo.py OUT.msh [--gap-um G] [--level L] [--h1-um H] [--hmax-um H] [--q Q]

The steel parts (yoke base and wall, bobbin, plate) and the two gap strips are tiled on one
tensor grid of r- and z-lines: every steel face line, the mid line between two faces, and the
end of the graded zone next to each face. Each tile is a transfinite (structured) mesh: cell
sizes grow geometrically from h1 at a face (ratio q) up to hmax, then stay at hmax; the gap
strips hold 8 layers. Level L divides h1, hmax and the gap layers' height by 2^L and takes
q -> q^(1/2^L) (every size halves). The air, the coil and the aluminium shaft are meshed
unstructured from the boundary sizes, growing to 6 mm at the 60 mm box.
Physical surfaces: 1 air (gap strips included), 2 shaft, 3 yoke, 4 bobbin, 5 coil, 6 plate;
lines 10 outer boundary, 11 axis.
"""
import argparse
import math

import gmsh

ap = argparse.ArgumentParser()
ap.add_argument("out")
ap.add_argument("--gap-um", type=float, default=62.4)
ap.add_argument("--level", type=float, default=0.0)
ap.add_argument("--h1-um", type=float, default=3.0)
ap.add_argument("--hmax-um", type=float, default=100.0)
ap.add_argument("--q", type=float, default=1.25)
ap.add_argument("--gap-layers", type=int, default=8)
a = ap.parse_args()
mm = 1e-3
g = a.gap_um * 1e-3  # mm
f = 2.0 ** -a.level
h1 = a.h1_um * 1e-3 * f  # mm
hmax = a.hmax_um * 1e-3 * f
q = a.q ** f
nlay = max(1, round(a.gap_layers / f))

# steel face lines (mm) and the steel rectangles of prototype.toml
RF = [1.0, 1.2, 2.6, 6.3, 7.5]
ZF = [0.0, 0.7, 3.2, 3.2 + g, 3.9 + g]
steel = {
    "yoke": [(1.2, 7.5, 0.0, 0.7), (6.3, 7.5, 0.7, 3.2)],
    "bobbin": [(1.2, 2.6, 0.7, 3.2)],
    "plate": [(1.0, 7.5, 3.2 + g, 3.9 + g)],
}
gaps = [(1.2, 2.6, 3.2, 3.2 + g), (6.3, 7.5, 3.2, 3.2 + g)]

# graded zone: m cells from h1 growing by q up to hmax
m = max(1, math.ceil(math.log(hmax / h1) / math.log(q)) + 1)
lg = h1 * (q ** m - 1) / (q - 1)


def grid(faces):
    """Lines and per-interval spacing kind: ('fine_at', end, n, coef) or ('uniform', n)."""
    lines, kinds = [], {}
    for a0, b0 in zip(faces, faces[1:]):
        if b0 - a0 < 1e-9:
            continue
        if abs(b0 - a0 - g) < 1e-9:  # the gap
            lines += [a0, b0]
            kinds[(a0, b0)] = ("uniform", nlay)
            continue
        mid = 0.5 * (a0 + b0)
        half = mid - a0
        pts = [a0]
        if half > 1.3 * lg:
            pts += [a0 + lg, mid, b0 - lg]
            kinds[(a0, a0 + lg)] = ("fine_at", a0, m, q)
            kinds[(a0 + lg, mid)] = ("uniform", math.ceil((half - lg) / hmax))
            kinds[(mid, b0 - lg)] = ("uniform", math.ceil((half - lg) / hmax))
            kinds[(b0 - lg, b0)] = ("fine_at", b0, m, q)
        else:
            # geometric from h1 over the half length: n cells, ratio c <= q fitted
            n = max(1, math.ceil(math.log(1 + half * (q - 1) / h1) / math.log(q)))
            lo_c, hi_c = 1.0 + 1e-12, q
            for _ in range(200):  # h1 (c^n - 1)/(c - 1) = half, by bisection
                c = 0.5 * (lo_c + hi_c)
                if h1 * (c ** n - 1) / (c - 1) > half:
                    hi_c = c
                else:
                    lo_c = c
            pts += [mid]
            kinds[(a0, mid)] = ("fine_at", a0, n, c)
            kinds[(mid, b0)] = ("fine_at", b0, n, c)
        lines += pts + [b0]
    lines = sorted(set(round(x, 12) for x in lines))
    return lines, {(round(k[0], 12), round(k[1], 12)): v for k, v in kinds.items()}


R, RK = grid(RF)
Z, ZK = grid(ZF)

gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
gmsh.model.add("prototype")
occ = gmsh.model.occ


def rect(r0, r1, z0, z1):
    return occ.addRectangle(r0 * mm, z0 * mm, 0, (r1 - r0) * mm, (z1 - z0) * mm)


tiles = []  # (tag, region name)
for name, rects in list(steel.items()) + [("air", gaps)]:
    for (r0, r1, z0, z1) in rects:
        rs = [x for x in R if r0 - 1e-9 <= x <= r1 + 1e-9]
        zs = [x for x in Z if z0 - 1e-9 <= x <= z1 + 1e-9]
        for ra, rb in zip(rs, rs[1:]):
            for za, zb in zip(zs, zs[1:]):
                tiles.append((rect(ra, rb, za, zb), name))
coil = rect(2.75, 6.15, 0.85, 3.05)
shaft = rect(0.0, 1.0, 0.3 + g, 3.9 + g)
Rb = 60.0
box = rect(0.0, Rb, -Rb, Rb)
tools = [(2, t) for t, _ in tiles] + [(2, coil), (2, shaft)]
out, omap = occ.fragment([(2, box)], tools)
occ.synchronize()

region_of = {}
for (t, name), img in zip(tiles, omap[1:1 + len(tiles)]):
    for d, s in img:
        region_of[s] = name
for d, s in omap[1 + len(tiles)]:
    region_of[s] = "coil"
for d, s in omap[2 + len(tiles)]:
    region_of[s] = "shaft"
tile_surfs = {s for (t, _), img in zip(tiles, omap[1:1 + len(tiles)]) for _, s in img}
for d, s in gmsh.model.getEntities(2):
    region_of.setdefault(s, "air")
tags = {"air": 1, "shaft": 2, "yoke": 3, "bobbin": 4, "coil": 5, "plate": 6}
for name, tag in tags.items():
    gmsh.model.addPhysicalGroup(2, [s for s, n in region_of.items() if n == name], tag)

eps = 1e-6  # bounding boxes carry OCC's tolerance (~1e-7 m)
outer, axis, device_curves = [], [], []
for d, c in gmsh.model.getEntities(1):
    x0, y0, _, x1, y1, _ = gmsh.model.getBoundingBox(1, c)
    if abs(x0) < eps and abs(x1) < eps and (y1 < (0.3 + g) * mm - eps or y0 > (3.9 + g) * mm - eps):
        axis.append(c)
    elif (abs(x0 - Rb * mm) < eps and abs(x1 - Rb * mm) < eps) or (
            abs(abs(y0) - Rb * mm) < eps and abs(abs(y1) - Rb * mm) < eps):
        outer.append(c)
    else:
        if abs(x0) < eps and abs(x1) < eps:
            axis.append(c)  # the shaft's axis segment
        device_curves.append(c)
gmsh.model.addPhysicalGroup(1, outer, 10)
gmsh.model.addPhysicalGroup(1, axis, 11)

# transfinite curves of the tiles
tile_curves = set()
for s in tile_surfs:
    for d, c in gmsh.model.getBoundary([(2, s)], oriented=False):
        tile_curves.add(abs(c))
eps = 1e-12  # point coordinates are exact
for c in tile_curves:
    # the curve's start and end in its own parametrization (the progression's direction)
    tb = gmsh.model.getParametrizationBounds(1, c)
    x0, y0, _ = gmsh.model.getValue(1, c, [tb[0][0]])
    x1, y1, _ = gmsh.model.getValue(1, c, [tb[1][0]])
    if abs(y0 - y1) < eps:  # horizontal: an r-interval
        lo, hi, first = x0 / mm, x1 / mm, x0 / mm
        kinds = RK
    else:
        lo, hi, first = y0 / mm, y1 / mm, y0 / mm
        kinds = ZK
    key = (round(min(lo, hi), 12), round(max(lo, hi), 12))
    k = kinds.get(key)
    if k is None:
        raise SystemExit(f"curve {c} on {key}: no interval kind")
    if k[0] == "uniform":
        gmsh.model.mesh.setTransfiniteCurve(c, k[1] + 1)
    else:
        _, fine, n, coef = k
        # progression runs from the curve's first point: fine there -> coef, else 1/coef
        starts_fine = abs(first - fine) < 1e-9
        gmsh.model.mesh.setTransfiniteCurve(c, n + 1, "Progression", coef if starts_fine else 1.0 / coef)
for s in tile_surfs:
    gmsh.model.mesh.setTransfiniteSurface(s)

fld = gmsh.model.mesh.field
fd = fld.add("Distance")
fld.setNumbers(fd, "EdgesList", device_curves)
fld.setNumber(fd, "NNodesByEdge", 200)
ft = fld.add("Threshold")
fld.setNumber(ft, "InField", fd)
fld.setNumber(ft, "SizeMin", 2 * hmax * mm)
fld.setNumber(ft, "SizeMax", 6.0 * f * mm)
fld.setNumber(ft, "DistMin", 0.0)
fld.setNumber(ft, "DistMax", 6.0 * f / 0.25 * mm)
fld.setAsBackgroundMesh(ft)
gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 1)
gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
gmsh.option.setNumber("Mesh.Algorithm", 6)
gmsh.model.mesh.generate(2)
gmsh.option.setNumber("Mesh.MshFileVersion", 2.2)
gmsh.write(a.out)
n = len(gmsh.model.mesh.getNodes()[0])
_, etags, _ = gmsh.model.mesh.getElements(2)
print(f"nodes {n} triangles {sum(len(t) for t in etags)}")
gmsh.finalize()
