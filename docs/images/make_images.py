"""Regenerate the README picture: python docs/images/make_images.py (from the repo root)."""

from pathlib import Path

import camplace
from camplace.optimise import build_candidates

root = Path(__file__).resolve().parents[2]
results = root / "results"  # from: camplace solve --cameras 3 examples/trials/*.c3d
omap = camplace.load_map(results / "occlusion.npz")
lab = camplace.load_lab(results / "lab-default.yaml")
layout = camplace.load_layout(results / "layout.yaml", lab)
cands = build_candidates(omap, lab)
camplace.plot_map(
    omap,
    Path(__file__).with_name("solve-map.png"),
    cameras=layout.cameras,
    candidates=(cands.position, [cands.surface_of(i) for i in range(cands.n)]),
    dpi=90,
)
