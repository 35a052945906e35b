#!/usr/bin/env python3
"""Compare final velocities of the isolated-contact check (LIGGGHTS vs LAMMPS).
usage: python3 compare.py final-liggghts.txt final-lammps.txt"""
import sys
LABEL = {1: "pair head-on", 2: "pair head-on", 3: "pair oblique (stick)", 4: "pair oblique (stick)",
         5: "wall normal", 6: "wall oblique (stick)", 7: "wall sliding", 8: "wall oblique+spin"}
def rd(fn):
    rows = {}
    lines = open(fn).read().split("\n")
    i = [n for n, l in enumerate(lines) if l.startswith("ITEM: ATOMS")][0] + 1
    for l in lines[i:]:
        if l.strip():
            f = l.split(); rows[int(f[0])] = [float(x) for x in f[1:]]
    return rows
a, b = rd(sys.argv[1]), rd(sys.argv[2])
print("id %-22s %-12s %-12s %-12s %-12s" % ("contact", "|dv|/|v|", "|dw|/|w|", "vz lig", "vz lmp"))
for k in sorted(a):
    va, vb = a[k][:3], b[k][:3]; wa, wb = a[k][3:], b[k][3:]
    nv = max(sum(x*x for x in va) ** 0.5, 1e-30); nw = sum(x*x for x in wa) ** 0.5
    dv = sum((x-y)**2 for x, y in zip(va, vb)) ** 0.5 / nv
    dw = (sum((x-y)**2 for x, y in zip(wa, wb)) ** 0.5 / nw) if nw > 0 else 0.0
    print("%d  %-22s %-12.3g %-12.3g %-12.9g %-12.9g" % (k, LABEL.get(k, ""), dv, dw, va[2], vb[2]))
