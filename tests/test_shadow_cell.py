"""The shadow layers on their own cell (``grid.shadow_cell``): exact at the shadow cell's
centres, each map cell taking its shadow cell's count; ``shadow_cell`` equal to the map
cell counts every layer on the map cell, as before."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from camplace.io.lab import parse_lab
from camplace.mapping.counts import to_map_cells
from camplace.mapping.occlusion import occlusion_map
from camplace.mapping.raster import count_segment_shadows
from camplace.model import Body, Box, Lab, Obstacle, Segments, SegmentSpec, Trial

# a room whose sides are whole numbers of 6 cm shadow cells (and of 2 cm map cells)
ROOM = Box([-1.2, -1.8, 0.0], [4.8, 1.8, 2.4])
# the limb A-B as the lab's one body segment: C, D and E on its skin get it as their host
LIMB = Body(template="none", segments=(SegmentSpec("ab", ("A",), ("B",), 0.08),))
FINE = Lab(room=ROOM, cell=0.02, shadow_cell=0.02, body=LIMB)
PILLAR = Obstacle(name="pillar", kind="box", lo=np.array([3.0, 1.0, 0.0]), hi=np.array([3.4, 1.4, 2.0]))


def _trial(seed=1, n_frames=4):
    """A vertical limb A-B and three markers on its skin (C, D, E: hosted by it), moving
    along x with a little noise."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, n_frames)
    base = np.stack([0.5 + 2.0 * t, 0.1 + 0 * t, 1.0 + 0 * t], axis=1)
    offsets = np.array([[0, 0, 0.3], [0, 0, -0.3], [0.09, 0, 0], [0, 0.09, 0.1], [-0.07, -0.06, -0.1]])
    pos = base[:, None, :] + offsets[None] + rng.uniform(-0.005, 0.005, size=(n_frames, 5, 3))
    return Trial(name="walk", labels=tuple("ABCDE"), positions=pos, rate=100, frames=np.arange(n_frames), radius=0.007)


def _segments(trial: Trial) -> Segments:
    p = trial.positions
    defines = np.zeros((1, trial.n_markers), bool)
    defines[0, [0, 1]] = True
    return Segments(("ab",), p[:, [0]], p[:, [1]], np.array([0.08]), defines, template="hand")


def test_to_map_cells_is_each_cells_shadow_cell():
    rng = np.random.default_rng(0)
    coarse = rng.integers(0, 50, size=(4, 5))
    fine = to_map_cells(coarse, 3, (11, 13))
    assert fine.shape == (11, 13)
    for r in range(11):
        for c in range(13):
            assert fine[r, c] == coarse[r // 3, c // 3]


def test_the_ratio_is_a_whole_number_of_map_cells():
    assert Lab(room=ROOM, cell=0.01, shadow_cell=0.04).shadow_ratio() == 4
    assert Lab(room=ROOM, cell=0.01, shadow_cell=0.044).shadow_ratio() == 4
    assert Lab(room=ROOM, cell=0.05, shadow_cell=0.04).shadow_ratio() == 1  # never finer than the map
    lab = Lab(room=ROOM, cell=0.02, shadow_cell=0.06)
    for fine, coarse in zip(lab.surfaces(), lab.shadow_surfaces()):
        assert coarse.cell == pytest.approx(0.06) and np.array_equal(coarse.origin, fine.origin)
        assert coarse.shape == (-(-fine.shape[0] // 3), -(-fine.shape[1] // 3))


@pytest.mark.parametrize("layers", ["body", "facing", "obstacles"])
def test_a_coarse_shadow_layer_is_the_layer_counted_on_the_coarse_grid(layers):
    """At 2 cm with 6 cm shadow cells, each shadow layer equals the same layer of a lab
    whose map cell is 6 cm, repeated 3 x 3: the counts are those at the 6 cm centres."""
    trial = _trial()
    fine = replace(FINE, shadow_cell=0.06, obstacles=(PILLAR,))
    coarse = replace(FINE, cell=0.06, shadow_cell=0.06, obstacles=(PILLAR,))
    a = occlusion_map(trial, fine, layers=layers)
    b = occlusion_map(trial, coarse, layers=layers)
    total = 0
    for name, smap in a.surfaces.items():
        got = smap.layers[layers]
        want = to_map_cells(b[name].layers[layers], 3, got.shape)
        np.testing.assert_array_equal(got, want, err_msg=name)
        total += int(got.sum())
    assert total > 0  # the test sees shadows


def test_the_map_cell_counts_every_layer_as_before():
    """``shadow_cell`` = ``cell``: the body layer is the rasteriser's on the map's own surfaces."""
    trial = _trial(2)
    segs = _segments(trial)
    omap = occlusion_map(trial, FINE, layers="body", segments=segs)
    direct = count_segment_shadows(trial.positions, trial.radius, segs, FINE.surfaces())
    for surface, want in zip(FINE.surfaces(), direct):
        np.testing.assert_array_equal(omap[surface.name].layers["body"], want)


def test_the_merges_layer_never_uses_the_shadow_cell():
    trial = _trial(3)
    a = occlusion_map(trial, FINE, layers="merges")
    b = occlusion_map(trial, replace(FINE, shadow_cell=0.1), layers="merges")
    for name in a.surfaces:
        np.testing.assert_array_equal(a[name].counts, b[name].counts)


def test_the_lab_file_key():
    lab = parse_lab("room: {x: [0, 6], y: [0, 4], z: [0, 3]}\ngrid: {cell: 0.01, shadow_cell: 0.05}\n", "lab.yaml")
    assert lab.shadow_cell == 0.05 and lab.shadow_ratio() == 5
    mm = parse_lab("units: mm\nroom: {x: [0, 6000], y: [0, 4000], z: [0, 3000]}\ngrid: {cell: 10, shadow_cell: 30}\n", "lab.yaml")
    assert mm.shadow_cell == pytest.approx(0.03)
    with pytest.raises(Exception, match="grid.shadow_cell"):
        parse_lab("room: {x: [0, 6], y: [0, 4], z: [0, 3]}\ngrid: {shadow_cell: -1}\n", "lab.yaml")
