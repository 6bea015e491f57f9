"""Regenerate the pictures of docs/many-cameras.md (from the repo root):

    camplace solve --cameras 12 --lab configs/sports-lab.yaml examples/trials/*.c3d --out results-sports12
    python docs/images/make_many_cameras.py

Draws the solve's map (total only) and plan view at a small resolution, with the
cameras of results-sports12/layout.yaml.
"""

from pathlib import Path

import camplace
from camplace.optimise import build_candidates

root = Path(__file__).resolve().parents[2]
results = root / "results-sports12"
here = Path(__file__).parent
lab = camplace.load_lab(root / "configs/sports-lab.yaml")
omap = camplace.load_map(results / "occlusion.npz")
layout = camplace.load_layout(results / "layout.yaml", lab)
cands = build_candidates(omap, lab)
camplace.plot_map(
    omap,
    here / "many-cameras-map.png",
    cameras=layout.cameras,
    candidates=(cands.position, [cands.surface_of(i) for i in range(cands.n)]),
    dpi=60,
)
camplace.plot_top_view(lab, [layout], target=layout.target, path=here / "many-cameras-plan.png", dpi=60)
