"""Tables of docs/reproduction.md from the sweeps' sweep.csv files (python3, no dependencies).

  python3 docs/reproduction/collect.py docs/reproduction/sweep-2x-a.csv docs/reproduction/sweep-2x-b.csv

Each file is one packing; rows are matched across files by their readings (every swept key but the packing's
start_from prefix), and the spread over the packings is the noise floor printed beside each reading.
"""
import csv
import sys


def reading(r):
    # the in-situ state's folder names its bonding and its packing: insitu-mean, insitu-mean-b (the sweeps in
    # docs/reproduction/) or runs/half/insitu-a-mean, runs/half/insitu-b-before (half-size/half-size.sh)
    folder = r["start_from"].strip('"').split("/")[-2]
    parts = [w for w in folder.split("-")[1:] if w not in ("a", "b")]
    start = "-".join(parts)
    return (start, r["stage.excavate.local_damping"], r["stage.excavate.excavate.release_cycles"])


def main(files):
    packs = [{reading(r): r for r in csv.DictReader(open(f))} for f in files]
    keys = [k for k in packs[0] if all(k in p for p in packs)]
    print("| bonded at | damping (excavation) | release (cycles) | cracks in 3 R0, per packing | spread | "
          "R_d/R0 (95 %) | connected: cracks, R/R0 | shape, lobe (°) | convergence (µm) | monitor head at the end (m) | "
          "head drop after (cycles) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for k in keys:
        rs = [p[k] for p in packs]
        n = [int(r["cracks_in_zone"]) for r in rs]
        j = lambda col, f=str: " / ".join(f(r[col]) if r[col] else "–" for r in rs)
        print(f"| {'seating (0.1 MPa)' if k[0] == 'before' else 'isotropic mean (2 MPa)'} | {k[1]} | {k[2]} | "
              f"{' / '.join(map(str, n))} ({'/'.join(r['tensile_in_zone'] + 't ' + r['shear_in_zone'] + 's' for r in rs)}) | "
              f"{max(n) - min(n)} | {j('damage_radius_ratio')} | "
              f"{' / '.join(r['connected_cracks'] + ', ' + r['connected_radius_ratio'] for r in rs)} | "
              f"{' / '.join(r['shape'] + ', ' + (r['localisation_angle_deg'] or '–') for r in rs)} | "
              f"{j('convergence_um')} | {j('monitor_final_head_m', lambda v: f'{float(v):.2f}')} | "
              f"{j('head_drop_after_cycles')} |")


if __name__ == "__main__":
    main(sys.argv[1:])
