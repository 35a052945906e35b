#!/usr/bin/env python3
"""Reference for the tunnel problem at steady state (t = 0.5 s is ~2 L²/D: the transient has settled;
check timeseries.csv): h = A ln(r/r0) + sum_n C_n (r^4n - r0^8n / r^4n) cos(4n θ), h(r0) = 0,
fitted by least squares to h = 25 on the square's side (residual ~1e-13 m with 20 modes).

Usage: exact_steady.py SEEPDEM_OUT [FIPY_HEADS.npy]   prints JSON: exact monitor head, inflow, and the
max / rms |h - h_exact| / 25 over seepdem's cells (and FiPy's, if its heads are given)."""
import csv, json, os, sys
import numpy as np

r0, a, H, N = 0.01, 0.05, 25.0, 20
xc, yc = 0.05, 0.05

def basis(r, t):
    cols = [np.log(r / r0)]
    for n in range(1, N + 1):
        k = 4 * n
        cols.append(((r / a) ** k - (r0 / a) ** (2 * k) * (a / r) ** k) * np.cos(k * t) / np.sqrt(2) ** k)
    return np.array(cols).T

t = np.linspace(0, np.pi / 4, 2000)
A = basis(a / np.cos(t), t)
c = np.linalg.lstsq(A, H * np.ones_like(t), rcond=None)[0]
resid = float(np.abs(A @ c - H).max())

def exact(x, y):
    dx, dy = np.asarray(x) - xc, np.asarray(y) - yc
    return basis(np.hypot(dx, dy), np.arctan2(dy, dx)) @ c

out = sys.argv[1]
rows = list(csv.DictReader(open(os.path.join(out, "cells.csv"))))
x = np.array([float(r["x_m"]) for r in rows]); y = np.array([float(r["y_m"]) for r in rows])
hs = np.array([float(r["head_m"]) for r in rows])
he = exact(x, y)
res = {
    "bc_residual_m": resid,
    "monitor_head_exact_m": float(exact([0.03], [0.05])[0]),
    "tunnel_inflow_exact_m3_per_s_per_m_K1e-6": float(2 * np.pi * c[0] * 1e-6),
    "seepdem_max_err_over_25": float(np.abs(hs - he).max() / H),
    "seepdem_rms_err_over_25": float(np.sqrt(np.mean((hs - he) ** 2)) / H),
}
if len(sys.argv) > 2:
    hf = np.load(sys.argv[2])
    res["fipy_max_err_over_25"] = float(np.abs(hf - he).max() / H)
    res["fipy_rms_err_over_25"] = float(np.sqrt(np.mean((hf - he) ** 2)) / H)
print(json.dumps(res, indent=1))
