"""Measure how often the raster kernel and the brute-force predicate disagree.

    python benchmarks/raster_agreement.py [--cones 100000] [--seed 0]

Draws cones of every kind in ``benchmarks/raster_cases.py`` (ellipse, parabola and hyperbola
sections, apex on or near a wall, apex outside, tiny, wide, lattice ties ...) over the
small test room, counts them with :func:`camplace.mapping.raster.count_cones` and with the
predicate evaluated on every cell, and reports the cells where they differ together with
the predicate's relative margin |d*d - c*c*w.w| / w.w there.
"""

from __future__ import annotations

import time

import harness
import numpy as np
from raster_cases import CELL, KINDS, ROOM, random_cones

from camplace.mapping.raster import count_cones
from camplace.model import Cones


def brute_force(cones: Cones, centres: np.ndarray, batch: int = 256):
    """Per-cell counts over all cones, and the smallest relative margin of each cell."""
    counts = np.zeros(len(centres), dtype=np.int64)
    for start in range(0, len(cones), batch):
        a = cones.apex[start : start + batch, None, :]
        ax = cones.axis[start : start + batch]
        c = cones.cos_half[start : start + batch, None]
        w = centres[None] - a
        d = w[..., 0] * ax[:, None, 0] + w[..., 1] * ax[:, None, 1] + w[..., 2] * ax[:, None, 2]
        ww = w[..., 0] * w[..., 0] + w[..., 1] * w[..., 1] + w[..., 2] * w[..., 2]
        counts += ((d >= 0) & (d * d >= c * c * ww)).sum(axis=0)
    return counts


def per_cone_disagreements(cones, surfaces):
    """(cone, surface, row, col, kernel says, margin) of every disagreeing cell."""
    out = []
    for k in range(len(cones)):
        one = Cones(cones.apex[k : k + 1], cones.axis[k : k + 1], cones.cos_half[k : k + 1])
        fast = count_cones(one, surfaces)
        for si, s in enumerate(surfaces):
            centres = s.cell_centres()
            w = centres - one.apex[0]
            a = one.axis[0]
            c = one.cos_half[0]
            d = w[..., 0] * a[0] + w[..., 1] * a[1] + w[..., 2] * a[2]
            ww = w[..., 0] * w[..., 0] + w[..., 1] * w[..., 1] + w[..., 2] * w[..., 2]
            slow = (d >= 0) & (d * d >= c * c * ww)
            for r, col in zip(*np.nonzero(fast[si] != slow)):
                with np.errstate(invalid="ignore", divide="ignore"):
                    margin = abs(d[r, col] * d[r, col] - c * c * ww[r, col]) / ww[r, col]
                out.append((k, s.name, int(r), int(col), int(fast[si][r, col]), float(margin)))
    return out


def main(argv=None) -> int:
    parser = harness.parser(__doc__.splitlines()[0])
    parser.add_argument("--cones", type=int, default=100_000, help="total number of cones")
    parser.add_argument("--seed", type=int, default=0)
    args = harness.parse(parser, argv)
    surfaces = ROOM.surfaces(CELL)
    n_cells = sum(s.shape[0] * s.shape[1] for s in surfaces)
    per_kind = max(1, args.cones // len(KINDS))
    rng = np.random.default_rng(args.seed)
    print(f"{per_kind} cones x {len(KINDS)} kinds, {len(surfaces)} surfaces, {n_cells} cells, cell {CELL} m")
    total_bad = 0
    t0 = time.perf_counter()
    worst = 0.0
    for kind in KINDS:
        bad_cells = 0
        cones_involved = 0
        details = []
        for start in range(0, per_kind, 2000):
            cones = random_cones(rng, min(2000, per_kind - start), kind)
            fast = count_cones(cones, surfaces)
            batch_bad = 0
            for s, f in zip(surfaces, fast):
                slow = brute_force(cones, s.cell_centres().reshape(-1, 3)).reshape(s.shape)
                batch_bad += int(np.abs(f - slow).sum())
            if batch_bad:
                found = per_cone_disagreements(cones, surfaces)
                cones_involved += len({k for k, *_ in found})
                details.extend(found)
            bad_cells += batch_bad
        total_bad += bad_cells
        margins = [m for *_, m in details]
        worst = max([worst] + [m for m in margins if m == m])
        print(
            f"  {kind:15s} cone-cell disagreements: {bad_cells}"
            + (f" in {cones_involved} cones (max relative margin {max(margins):.3g})" if margins else "")
        )
        harness.emit(
            kind,
            cones=per_kind,
            disagreements=bad_cells,
            cones_involved=cones_involved,
            max_relative_margin=max(margins) if margins else None,
        )
        for item in details[:8]:
            print("     cone {} {} ({}, {}) kernel={} margin={:.3g}".format(*item))
    print(
        f"total: {total_bad} disagreements over {per_kind * len(KINDS)} cones x {n_cells} cells "
        f"({per_kind * len(KINDS) * n_cells:.3g} cone-cell pairs) in {time.perf_counter() - t0:.0f} s; largest relative margin at a disagreeing cell "
        f"{worst:.3g} (NaN margins: centre exactly at the apex)"
    )
    harness.emit(
        "total",
        cones=per_kind * len(KINDS),
        cells=n_cells,
        disagreements=total_bad,
        seconds=time.perf_counter() - t0,
        max_relative_margin=worst,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
