#!/usr/bin/env python3
"""Collect the excavation runs (runs/quick-*, runs/sweep-*, and the full-size runs/excavation-* of run-full.sh) into
docs/excavation/: a table of the damage measures (table.md, table.csv) and small copies of each run's crack map and
stress cross (palette PNGs, 480 px). For full-size runs the stage times come from runs/<scheme>.log (run-full.sh
stamps each log line).
Usage: python3 docs/excavation/make_figures.py   (from the repository root; needs Pillow)"""
import csv, glob, json, os
from PIL import Image

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(os.path.dirname(here))
rows = []
def stage_seconds(log):
    """Seconds of the in-situ and excavation stages from a stamped log (None when not available)."""
    if not os.path.exists(log):
        return None, None
    stamps = {}
    for line in open(log):
        t, _, text = line.partition(" ")
        if text.startswith("stage in-situ: ") and "cycles, ended by" in text:
            stamps["insitu_end"] = float(t)
        if text.startswith("stage excavate: excavated"):
            stamps["exc_start"] = float(t)
        if text.startswith("stage excavate: ") and "cycles, ended by" in text:
            stamps["exc_end"] = float(t)
    exc = stamps["exc_end"] - stamps["exc_start"] if "exc_end" in stamps and "exc_start" in stamps else None
    return None, exc


runs = sorted(glob.glob(os.path.join(root, "runs", "quick-excavation-*"))) + sorted(glob.glob(os.path.join(root, "runs", "sweep-*")))
runs += sorted(d for d in glob.glob(os.path.join(root, "runs", "excavation-*")) if os.path.isdir(d))
for d in runs:
    sp = os.path.join(d, "summary.json")
    if not os.path.exists(sp):
        continue
    s = json.load(open(sp))
    t = s["tunnel"]
    z = t["damage_zone"]
    walls = {w["name"]: w["stress_pa"] for w in s["walls"]}
    base = os.path.basename(d)
    name = base.replace("quick-excavation-", "").replace("sweep-", "sweep ").replace("excavation-", "full ")
    _, exc_s = stage_seconds(os.path.join(root, "runs", base + ".log"))
    # the damage zone without the far field: cracks since excavation within 3 R0 of the centre (the servo walls'
    # corners crack in every scheme and dominate the 95 % radius when the zone itself holds few cracks)
    cx, cy = t["center_m"]
    r0 = t["r0_m"]
    radii, near_t, near_s = [], [], []
    with open(os.path.join(d, "cracks.csv")) as f:
        for c in csv.DictReader(f):
            if int(c["cycle"]) >= t["excavated_at_cycle"]:
                rr = ((float(c["x_m"]) - cx) ** 2 + (float(c["y_m"]) - cy) ** 2) ** 0.5 / r0
                if rr <= 3.0:
                    radii.append(rr)
                    (near_t if c["type"] == "tensile" else near_s).append(rr)
    radii.sort()
    near_n = len(radii)
    near_rd = radii[max(0, int(-(-0.95 * near_n // 1)) - 1)] if radii else None
    rows.append({
        "scheme": name,
        "sigma_x_MPa": round((walls["xmin"] + walls["xmax"]) / 2e6, 3),
        "sigma_y_MPa": round((walls["ymin"] + walls["ymax"]) / 2e6, 3),
        "cycles": s["cycles"],
        "particles": s["particles"],
        "cracks": s["cracks_total"],
        "cracks_since_excavation": z["cracks"],
        "tensile": s["cracks_tensile"],
        "shear": s["cracks_shear"],
        "Rd_over_R0": "" if not z["cracks"] else round(z["damage_radius_ratio"], 2),
        "localisation_deg": "" if z["localisation_angle_deg"] is None else round(z["localisation_angle_deg"]),
        "tensile_mean_r_over_R0": "" if z["tensile_mean_radius_ratio"] is None else round(z["tensile_mean_radius_ratio"], 2),
        "shear_mean_r_over_R0": "" if z["shear_mean_radius_ratio"] is None else round(z["shear_mean_radius_ratio"], 2),
        "convergence_um": round(t["convergence_m"] * 1e6, 2),
        "cracks_within_3R0": near_n,
        "Rd_within_3R0_over_R0": "" if not near_n else round(near_rd, 2),
        "within_3R0_tensile_shear": f"{len(near_t)}/{len(near_s)}",
        "within_3R0_mean_r_tensile_shear": "/".join("–" if not v else f"{sum(v) / len(v):.2f}" for v in (near_t, near_s)),
        "wall_clock_s": round(s["wall_clock_s"], 1),
        "excavation_stage_s": "" if exc_s is None else round(exc_s),
        "excavation_cycles": next((st["cycles"] for st in s["stages"] if st["name"] == "excavate"), ""),
    })
    # the stress cross only where it adds something: runs with cracks, and the highest stress of each study ratio
    figs = ["crack_map"] + (["stress_cross"] if s["cracks_total"] > 0 or name in ("1to1-3", "1to2-1.5", "1to3-1") else [])
    if name.startswith("full "):
        figs = ["crack_map", "stress_cross", "crack_rose"]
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
