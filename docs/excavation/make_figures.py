#!/usr/bin/env python3
"""Collect the excavation runs (runs/quick-*, runs/sweep-*) into docs/excavation/: a table of the damage measures
(table.md, table.csv) and small copies of each run's crack map and stress cross (palette PNGs, 480 px).
Usage: python3 docs/excavation/make_figures.py   (from the repository root; needs Pillow)"""
import csv, glob, json, os
from PIL import Image

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(os.path.dirname(here))
rows = []
for d in sorted(glob.glob(os.path.join(root, "runs", "quick-excavation-*")) + sorted(glob.glob(os.path.join(root, "runs", "sweep-*")))):
    sp = os.path.join(d, "summary.json")
    if not os.path.exists(sp):
        continue
    s = json.load(open(sp))
    t = s["tunnel"]
    z = t["damage_zone"]
    walls = {w["name"]: w["stress_pa"] for w in s["walls"]}
    name = os.path.basename(d).replace("quick-excavation-", "").replace("sweep-", "sweep ")
    rows.append({
        "scheme": name,
        "sigma_x_MPa": round((walls["xmin"] + walls["xmax"]) / 2e6, 3),
        "sigma_y_MPa": round((walls["ymin"] + walls["ymax"]) / 2e6, 3),
        "cycles": s["cycles"],
        "cracks": s["cracks_total"],
        "tensile": s["cracks_tensile"],
        "shear": s["cracks_shear"],
        "Rd_over_R0": "" if not z["cracks"] else round(z["damage_radius_ratio"], 2),
        "localisation_deg": "" if z["localisation_angle_deg"] is None else round(z["localisation_angle_deg"]),
        "tensile_mean_r_over_R0": "" if z["tensile_mean_radius_ratio"] is None else round(z["tensile_mean_radius_ratio"], 2),
        "shear_mean_r_over_R0": "" if z["shear_mean_radius_ratio"] is None else round(z["shear_mean_radius_ratio"], 2),
        "convergence_um": round(t["convergence_m"] * 1e6, 2),
        "wall_clock_s": round(s["wall_clock_s"], 1),
    })
    # the stress cross only where it adds something: runs with cracks, and the highest stress of each study ratio
    figs = ["crack_map"] + (["stress_cross"] if s["cracks_total"] > 0 or name in ("1to1-3", "1to2-1.5", "1to3-1") else [])
    for fig in figs:
        src = os.path.join(d, "figures", fig + ".png")
        if os.path.exists(src):
            im = Image.open(src).convert("RGB")
            im.thumbnail((480, 480))
            im.quantize(colors=64, method=Image.Quantize.FASTOCTREE).save(os.path.join(here, f"{name.replace(' ', '-')}-{fig}.png"), optimize=True)
keys = list(rows[0].keys()) if rows else []
with open(os.path.join(here, "table.csv"), "w", newline="") as f:
    w = csv.DictWriter(f, keys)
    w.writeheader()
    w.writerows(rows)
with open(os.path.join(here, "table.md"), "w") as f:
    f.write("| " + " | ".join(keys) + " |\n|" + "---|" * len(keys) + "\n")
    for r in rows:
        f.write("| " + " | ".join(str(r[k]) for k in keys) + " |\n")
print(open(os.path.join(here, "table.md")).read())
