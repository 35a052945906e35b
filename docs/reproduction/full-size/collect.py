"""docs/reproduction/full-size.csv from the full-size runs' summary.json files (python3, no dependencies).

  python3 docs/reproduction/full-size/collect.py runs/full > docs/reproduction/full-size.csv

One row per excavation run (exc-*, support-a/* and support-b/*): its packing, bonding, damping, stresses, and the damage-zone,
monitor and convergence measures of `tunnel.damage_zone` (within 3 R0), with the in-situ stage's pre-excavation
cracks and the run's state hash.
"""
import csv
import json
import os
import sys
import tomllib

COLS = ["run", "packing", "fluid", "bonded_at", "damping", "release_cycles", "sigma_x_MPa", "sigma_y_MPa", "support_trigger",
        "support_on_cycle", "cracks_before_excavation", "cracks_since_excavation", "cracks_in_zone",
        "tensile_in_zone", "shear_in_zone", "damage_radius_ratio", "damage_radius_ratio_all", "connected_cracks",
        "connected_radius_ratio", "boundary_layer_cracks", "shape", "lobe_deg", "shear_minus_tensile_mean_r",
        "convergence_um", "monitor_max_head_m", "monitor_final_head_m", "head_drop_cycle", "tunnel_inflow_m3_per_s_m", "bonds_cut",
        "wall_clock_s", "state_hash"]


def inflow(s):
    """The tunnel inflow at the last exchange, m³/s per metre (`fluid.last`, numbers or, before 2026-12-17, strings)."""
    f = s.get("fluid")
    if not f:
        return ""
    v = f["last"][f["columns"].index("tunnel_inflow_m3_per_s")]
    return f"{float(v):.3e}"


def row(root, name, insitu_of):
    d = os.path.join(root, name)
    s = json.load(open(os.path.join(d, "summary.json")))
    sc = tomllib.load(open(os.path.join(d, "scenario.toml"), "rb"))
    exc = next(st for st in sc["stage"] if "excavate" in st)
    t = s["tunnel"]
    z = t["damage_zone"]
    m = (s.get("monitors") or [{}])[0]
    sup = s.get("support") or {}
    insitu = insitu_of(sc)
    pre = json.load(open(os.path.join(root, insitu, "summary.json")))["cracks_total"] if insitu else ""
    damping = exc.get("local_damping", sc.get("damping", {}).get("local", 0.0))
    sx, sy = [v / 1e6 for v in exc["servo"]["stress"]]
    fl = sc.get("fluid")
    heads = [b["head"] for b in (fl or {}).get("boundary", {}).values() if "head" in b]
    fluid = f"{fl.get('mode', 'steady')} {max(heads):g} m" if fl and heads else ("yes" if fl else "none")
    return {
        "run": name, "packing": "b" if "-b-" in (insitu or name) else "a", "fluid": fluid,
        "bonded_at": "start" if "start" in (insitu or "") else "isotropic-mean", "damping": damping,
        "release_cycles": exc["excavate"].get("release_cycles", 0),
        "sigma_x_MPa": sx, "sigma_y_MPa": sy, "support_trigger": sup.get("trigger_cracks", ""),
        "support_on_cycle": sup.get("switched_on_at_cycle") or "", "cracks_before_excavation": pre,
        "cracks_since_excavation": s["cracks_total"], "cracks_in_zone": z["cracks_in_zone"],
        "tensile_in_zone": z["tensile_in_zone"], "shear_in_zone": z["shear_in_zone"],
        "damage_radius_ratio": f"{z['damage_radius_ratio']:.2f}",
        "damage_radius_ratio_all": f"{z['damage_radius_ratio_all']:.2f}", "connected_cracks": z["connected_cracks"],
        "connected_radius_ratio": f"{z['connected_radius_ratio']:.2f}",
        "boundary_layer_cracks": z["boundary_layer_cracks"], "shape": z["shape"],
        "lobe_deg": f"{z['localisation_angle_deg']:.0f}",
        "shear_minus_tensile_mean_r": f"{z['shear_mean_radius_ratio'] - z['tensile_mean_radius_ratio']:.3f}",
        "convergence_um": f"{t['convergence_m'] * 1e6:.1f}",
        "monitor_max_head_m": f"{m['max_head_m']:.3f}" if m.get("max_head_m") is not None else "",
        "monitor_final_head_m": f"{m['last_head_m']:.3f}" if m.get("last_head_m") is not None else "", "head_drop_cycle": m.get("head_drop_cycle") or "",
        "tunnel_inflow_m3_per_s_m": inflow(s),
        "bonds_cut": t["bonds_cut"], "wall_clock_s": f"{s.get('wall_clock_s', 0):.0f}", "state_hash": s["state_hash"],
    }


def main(root):
    def insitu_of(sc):
        parts = sc.get("start_from", "").split("/")
        return parts[-2] if len(parts) >= 2 and "insitu" in parts[-2] else None

    names = sorted(n for n in os.listdir(root) if n.startswith("exc-") and os.path.exists(os.path.join(root, n, "summary.json")))
    for study in ["support-a", "support-b"]:
        sup = os.path.join(root, study)
        if os.path.isdir(sup):
            names += [f"{study}/{n}" for n in sorted(os.listdir(sup))
                      if os.path.exists(os.path.join(sup, n, "summary.json")) and n != "specimen"]
    w = csv.DictWriter(sys.stdout, COLS)
    w.writeheader()
    for n in names:
        w.writerow(row(root, n, insitu_of))


if __name__ == "__main__":
    main(sys.argv[1])
