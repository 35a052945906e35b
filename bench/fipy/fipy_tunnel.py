#!/usr/bin/env python3
"""FiPy side of the issue-4 benchmark: the transient tunnel problem on exactly seepdem's cells.

Usage: fipy_tunnel.py SEEPDEM_OUT [--dt 0.005] [--steps 100] [--K 1e-6] [--Ss 1e-4]

Reads SEEPDEM_OUT/mesh.json (points, cells as CCW vertex lists, patches: name -> [[v0, v1], ...]),
SEEPDEM_OUT/cells.csv and summary.json; builds a fipy Mesh2D on the same cells, solves
S_s dh/dt = div(K grad h) with implicit Euler (TransientTerm == DiffusionTerm), fixed heads on the
patches, and prints a JSON line with seconds per step (the `solve` calls only), the monitor head
and the max |h_fipy - h_seepdem| / 25 over the cells.

FiPy's DiffusionTerm on an unstructured mesh is a two-point flux (K * (h_N - h_P) / d_PN * |f|)
with no non-orthogonal correction, and fixed-value faces use the distance from the cell centre to
the face centre. seepdem's solver does correct for non-orthogonality, so part of the difference is
discretisation, not solver error (the square-tunnel mesh is non-orthogonal in the corner sectors).
"""
import argparse
import csv
import json
import os
import platform
import sys
import time

import numpy as np
import fipy
from fipy import CellVariable, DiffusionTerm, TransientTerm
from fipy.meshes.mesh2D import Mesh2D

ap = argparse.ArgumentParser()
ap.add_argument("out")
ap.add_argument("--dt", type=float, default=0.005)
ap.add_argument("--steps", type=int, default=100)
ap.add_argument("--K", type=float, default=1e-6)
ap.add_argument("--Ss", type=float, default=1e-4)
ap.add_argument("--h0", type=float, default=0.0)
ap.add_argument("--monitor", type=float, nargs=2, default=[0.03, 0.05])
ap.add_argument("--save", help="write the final heads (cell order) to this .npy")
ap.add_argument("--heads", default="left=25,right=25,top=25,bottom=25,tunnel=0")
a = ap.parse_args()

m = json.load(open(os.path.join(a.out, "mesh.json")))
pts = np.asarray(m["points"], dtype=float)           # (nV, 2)
cells = m["cells"]                                   # list of CCW vertex lists
nC = len(cells)

# unique faces from the cell polygons, keyed by the sorted vertex pair
face_id = {}
face_verts = []
cell_faces = []
for poly in cells:
    ids = []
    for i in range(len(poly)):
        v0, v1 = poly[i], poly[(i + 1) % len(poly)]
        key = (v0, v1) if v0 < v1 else (v1, v0)
        f = face_id.get(key)
        if f is None:
            f = len(face_verts)
            face_id[key] = f
            face_verts.append((v0, v1))   # first owner's CCW orientation
        ids.append(f)
    cell_faces.append(ids)
nF = len(face_verts)
maxf = max(len(c) for c in cell_faces)
cf = np.full((maxf, nC), -1, dtype=int)
for c, ids in enumerate(cell_faces):
    cf[: len(ids), c] = ids
if all(len(c) == maxf for c in cell_faces):
    cellFaceIDs = cf                                  # all quads here: a plain array
else:
    cellFaceIDs = np.ma.masked_values(cf, -1)         # mixed polygons need a masked array

mesh = Mesh2D(vertexCoords=pts.T.copy(),                          # (2, nV)
              faceVertexIDs=np.asarray(face_verts, dtype=int).T.copy(),  # (2, nF)
              cellFaceIDs=cellFaceIDs)                             # (maxFaces, nC)
assert mesh.numberOfCells == nC, (mesh.numberOfCells, nC)

# check: fipy's cell centres vs seepdem's
seep = {}
with open(os.path.join(a.out, "cells.csv")) as fh:
    for r in csv.DictReader(fh):
        seep[int(r["cell"])] = (float(r["x_m"]), float(r["y_m"]), float(r["head_m"]))
xs = np.array([seep[c][0] for c in range(nC)])
ys = np.array([seep[c][1] for c in range(nC)])
h_seep = np.array([seep[c][2] for c in range(nC)])
cx, cy = np.asarray(mesh.cellCenters)
centre_mismatch = float(max(np.abs(cx - xs).max(), np.abs(cy - ys).max()))
area_total = float(np.asarray(mesh.cellVolumes).sum())

head = CellVariable(mesh=mesh, name="head", value=a.h0)
heads = dict((kv.split("=")[0], float(kv.split("=")[1])) for kv in a.heads.split(","))
exterior = np.asarray(mesh.exteriorFaces)
fcx, fcy = np.asarray(mesh.faceCenters)
patched = np.zeros(nF, dtype=bool)
for name, faces in m["patches"].items():
    mask = np.zeros(nF, dtype=bool)
    for v0, v1 in faces:
        f = face_id[(v0, v1) if v0 < v1 else (v1, v0)]
        mask[f] = True
        # the patch face's centre, as a cross-check of the match
        c = 0.5 * (pts[v0] + pts[v1])
        assert abs(fcx[f] - c[0]) < 1e-12 and abs(fcy[f] - c[1]) < 1e-12
    assert exterior[mask].all(), name
    patched |= mask
    head.constrain(heads[name], where=mask)
assert (patched == exterior).all(), "every exterior face must be in a patch"

eq = TransientTerm(coeff=a.Ss) == DiffusionTerm(coeff=a.K)
solver = eq.getDefaultSolver(var=head) if hasattr(eq, "getDefaultSolver") else None
solver_name = type(solver).__module__ + "." + type(solver).__name__ if solver is not None else "?"

solve_s = 0.0
mon = []
for step in range(a.steps):
    t0 = time.perf_counter()
    eq.solve(var=head, dt=a.dt)
    solve_s += time.perf_counter() - t0
    mon.append(float(head([[a.monitor[0]], [a.monitor[1]]], order=1)[0]))

h = np.asarray(head.value)
if a.save:
    np.save(a.save, h)
d = np.hypot(cx - a.monitor[0], cy - a.monitor[1])
nearest = int(np.argmin(d))
seep_summary = json.load(open(os.path.join(a.out, "summary.json")))
res = {
    "fipy_version": fipy.__version__,
    "solver_suite": fipy.solvers.solver_suite,
    "solver": solver_name,
    "python": platform.python_version(),
    "numpy": np.__version__,
    "scipy": __import__("scipy").__version__,
    "cells": nC,
    "faces": nF,
    "centre_mismatch_m": centre_mismatch,
    "area_m2": area_total,
    "steps": a.steps,
    "dt_s": a.dt,
    "solve_seconds_per_step": solve_s / a.steps,
    "monitor_head_m_order1": mon[-1],
    "monitor_head_m_nearest_centre": float(h[nearest]),
    "monitor_nearest_cell": nearest,
    "monitor_head_m_seepdem": seep_summary["monitor_heads_m"][0],
    "max_abs_diff_over_25": float(np.abs(h - h_seep).max() / 25.0),
    "max_abs_diff_cell": int(np.argmax(np.abs(h - h_seep))),
    "rms_diff_over_25": float(np.sqrt(np.mean((h - h_seep) ** 2)) / 25.0),
    "head_min_m": float(h.min()),
    "head_max_m": float(h.max()),
}
print(json.dumps(res, indent=1))
