#!/usr/bin/env python3
"""Copy the full-size support-timing study (runs/support-timing, from
`seepdem study support-timing examples/support.toml --out runs/support-timing`) into docs/support-full/: its table
(support_timing.md, .csv, study.json) and small palette copies of its four figures (960 px wide at most).
Usage: python3 docs/support-full/collect.py   (from the repository root; needs Pillow)"""
import os, shutil
from PIL import Image

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(os.path.dirname(here))
run = os.path.join(root, "runs", "support-timing")
for name in ("support_timing.md", "support_timing.csv", "study.json"):
    shutil.copy(os.path.join(run, name), os.path.join(here, name))
for fig in ("head_vs_cycles", "cracks_vs_cycles", "crack_maps", "head_maps"):
    im = Image.open(os.path.join(run, "figures", fig + ".png")).convert("RGB")
    im.thumbnail((960, 960))
    im.quantize(colors=64, method=Image.Quantize.FASTOCTREE).save(os.path.join(here, fig + ".png"), optimize=True)
print(open(os.path.join(here, "support_timing.md")).read())
