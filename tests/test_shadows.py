"""The body and obstacle shadow rasteriser against literal grids, its brute-force twin
(``tests/support/twins/shadows.py``) and geometric laws.

Fast and twin must give identical int64 counts: both evaluate the rules of issue 8 on every
cell centre, the twin with its own formulas (segment distance by candidates, slabs, the
cylinder's clamped quadratic), so they can differ only on centres within rounding of a
shadow's boundary, which random and constructed cases here never produce.
"""

from __future__ import annotations

import doctest

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support.twins import shadows as twin

import camplace.mapping.raster.shadows
from camplace.mapping.raster import count_obstacle_shadows, count_segment_shadows, samples_inside
from camplace.model import Box, Obstacle, Segments, Surface

R_M = 0.007  # [m] marker radius
#: A 2 x 1.5 x 1 m room of 5 cm cells on all six surfaces.
ROOM = Box(np.array([0.0, 0.0, 0.0]), np.array([2.0, 1.5, 1.0]))
SURFACES = ROOM.surfaces(0.05)
FLOOR3 = Surface("floor", origin=(0, 0, 0), u=(1, 0, 0), v=(0, 1, 0), cell=1.0, shape=(3, 3))


def segs(start, end, radius, n_markers, defines=None):
    start = np.asarray(start, float)
    end = np.asarray(end, float)
    s = start.shape[1]
    if defines is None:
        defines = np.zeros((s, n_markers), bool)
    return Segments(tuple(f"s{k}" for k in range(s)), start, end, np.asarray(radius, float), defines)


def assert_same(fast, slow):
    assert len(fast) == len(slow)
    for a, b in zip(fast, slow):
        assert a.dtype == np.int64 and a.shape == b.shape
        np.testing.assert_array_equal(a, b)


def on_limb(rng, a, b, offset):
    """A point at ``offset`` from the axis a-b, across it, at a random place along it."""
    w = b - a
    n = np.cross(w, rng.normal(size=3))
    n /= np.linalg.norm(n)
    return a + rng.uniform(0.1, 0.9) * w + offset * n


# ----------------------------------------------------------------------------------------
# Literal grids


def test_doctests():
    assert doctest.testmod(camplace.mapping.raster.shadows, raise_on_error=False).failed == 0


def test_sphere_over_the_floor_shadows_one_cell():
    # Degenerate segment (a ball of 0.2 m) 1 m below the marker: the shadow on the floor,
    # 2 m below, has a radius of 2 tan(asin 0.2) = 0.41 m: the centre cell only.
    seg = segs([[[1.5, 1.5, 1.0]]], [[[1.5, 1.5, 1.0]]], [0.2], 1)
    got = count_segment_shadows([[[1.5, 1.5, 2.0]]], [0.0], seg, [FLOOR3])[0]
    np.testing.assert_array_equal(got, [[0, 0, 0], [0, 1, 0], [0, 0, 0]])


def test_floor_below_a_bar_counts_frames_and_markers():
    # Two frames, two markers over a bar: each (frame, marker) is one event.
    seg = segs([[[0.5, 1.5, 1.0]]] * 2, [[[2.5, 1.5, 1.0]]] * 2, [0.1], 2)
    pos = [[[1.5, 1.5, 2.0], [1.5, 1.5, 2.0]], [[1.5, 1.5, 2.0], [np.nan] * 3]]
    got = count_segment_shadows(pos, [0.0, 0.0], seg, [FLOOR3])[0]
    np.testing.assert_array_equal(got, [[0, 0, 0], [3, 3, 3], [0, 0, 0]])


def test_defining_markers_absent_segments_and_rho_zero_hide_nothing():
    start = [[[0.5, 1.5, 1.0]]]
    end = [[[2.5, 1.5, 1.0]]]
    pos = [[[1.5, 1.5, 2.0]]]
    assert count_segment_shadows(pos, [0.0], segs(start, end, [0.1], 1, [[True]]), [FLOOR3])[0].sum() == 0
    nan = [[[np.nan, 1.5, 1.0]]]
    assert count_segment_shadows(pos, [0.0], segs(nan, end, [0.1], 1), [FLOOR3])[0].sum() == 0
    # A marker closer to the axis than its own radius: rho = 0.
    inside = [[[1.5, 1.5, 1.005]]]
    assert count_segment_shadows(inside, [0.007], segs(start, end, [0.1], 1), [FLOOR3])[0].sum() == 0
    assert count_segment_shadows(pos, [0.0], segs(start, end, [0.0], 1), [FLOOR3])[0].sum() == 0


def test_box_over_the_floor():
    cube = Obstacle("cube", "box", lo=(0.5, 0.5, 0.0), hi=(2.5, 2.5, 1.0))
    got = count_obstacle_shadows([[[1.5, 1.5, 3.0]]], [0.0], [cube], [FLOOR3])[0]
    # Every floor centre is under the cube (its bottom face is the floor itself).
    np.testing.assert_array_equal(got, np.ones((3, 3)))
    small = Obstacle("small", "box", lo=(1.2, 1.2, 0.9), hi=(1.8, 1.8, 1.0))
    got = count_obstacle_shadows([[[1.5, 1.5, 3.0]]], [0.0], [small], [FLOOR3])[0]
    np.testing.assert_array_equal(got, [[0, 0, 0], [0, 1, 0], [0, 0, 0]])


def test_marker_inside_an_obstacle_is_left_out_and_counted():
    pillar = Obstacle("pillar", "cylinder", lo=(1.0, 1.0, 0.0), hi=(2.0, 2.0, 3.0), radius=0.5, axis=2)
    pos = [[[1.5, 1.5, 2.0], [0.5, 0.5, 2.0]], [[1.6, 1.4, 1.0], [np.nan] * 3]]
    assert list(samples_inside(pos, [pillar])) == [2]
    got = count_obstacle_shadows(pos, [0.0, 0.0], [pillar], [FLOOR3])[0]
    slow, inside = twin.count_obstacle_shadows(pos, [pillar], [FLOOR3])
    assert inside == [2]
    np.testing.assert_array_equal(got, slow[0])
    # Only the marker outside, seeing the floor behind the pillar.
    assert got.sum() > 0 and got[0, 0] == 0


def test_out_accumulates_and_empty_inputs():
    seg = segs([[[0.5, 1.5, 1.0]]], [[[2.5, 1.5, 1.0]]], [0.1], 1)
    out = [np.full((3, 3), 7, dtype=np.int64)]
    got = count_segment_shadows([[[1.5, 1.5, 2.0]]], [0.0], seg, [FLOOR3], out=out)
    assert got is out
    np.testing.assert_array_equal(out[0], 7 + np.array([[0, 0, 0], [1, 1, 1], [0, 0, 0]]))
    empty = Segments.empty(4, 2)
    assert count_segment_shadows(np.zeros((4, 2, 3)), [R_M, R_M], empty, SURFACES)[0].sum() == 0
    assert count_obstacle_shadows(np.zeros((4, 2, 3)), R_M, [], SURFACES)[0].sum() == 0


def test_bad_inputs_raise_clear_errors():
    seg = segs([[[0.5, 1.5, 1.0]]], [[[2.5, 1.5, 1.0]]], [0.1], 1)
    with pytest.raises(ValueError, match="positions must have shape"):
        count_segment_shadows(np.zeros((1, 3)), [0.0], seg, [FLOOR3])
    with pytest.raises(ValueError, match="radius must have shape"):
        count_segment_shadows(np.zeros((1, 1, 3)), [0.0, 1.0], seg, [FLOOR3])
    with pytest.raises(ValueError, match="marker radii"):
        count_segment_shadows(np.zeros((1, 1, 3)), [-1.0], seg, [FLOOR3])
    with pytest.raises(ValueError, match="frames"):
        count_segment_shadows(np.zeros((2, 1, 3)), [0.0], seg, [FLOOR3])
    with pytest.raises(ValueError, match="defines"):
        count_segment_shadows(np.zeros((1, 2, 3)), [0.0, 0.0], seg, [FLOOR3])
    with pytest.raises(TypeError, match="Segments"):
        count_segment_shadows(np.zeros((1, 1, 3)), [0.0], "legs", [FLOOR3])
    with pytest.raises(TypeError, match="Obstacle"):
        count_obstacle_shadows(np.zeros((1, 1, 3)), [0.0], ["stairs"], [FLOOR3])
    flat = Obstacle("flat", "box", lo=(0, 0, 0), hi=(1, 1, 0))
    with pytest.raises(ValueError, match="'flat'.*below hi"):
        count_obstacle_shadows(np.zeros((1, 1, 3)), [0.0], [flat], [FLOOR3])
    thin = Obstacle("thin", "cylinder", lo=(0, 0, 0), hi=(1, 1, 1), radius=0.0)
    with pytest.raises(ValueError, match="'thin'.*radius > 0"):
        count_obstacle_shadows(np.zeros((1, 1, 3)), [0.0], [thin], [FLOOR3])
    with pytest.raises(ValueError, match="out"):
        count_segment_shadows(np.zeros((1, 1, 3)), [0.0], seg, [FLOOR3], out=[np.zeros((2, 2), np.int64)])


# ----------------------------------------------------------------------------------------
# Against the twin


def random_body(rng, n_frames=2, n_markers=4, n_segments=3):
    pos = rng.uniform([0.3, 0.3, 0.1], [1.7, 1.2, 0.9], (n_frames, n_markers, 3))
    start = rng.uniform([0.3, 0.3, 0.1], [1.7, 1.2, 0.9], (n_frames, n_segments, 3))
    end = start + rng.normal(0, 0.25, (n_frames, n_segments, 3))
    radius = rng.uniform(0.02, 0.15, n_segments)
    return pos, start, end, radius


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(6))
def test_random_capsules_match_the_twin(seed):
    rng = np.random.default_rng(seed)
    pos, start, end, radius = random_body(rng)
    defines = rng.random((3, 4)) < 0.2
    seg = segs(start, end, radius, 4, defines)
    assert_same(count_segment_shadows(pos, R_M, seg, SURFACES), twin.count_segment_shadows(pos, R_M, seg, SURFACES))


@pytest.mark.twins
@pytest.mark.parametrize("offset", [-0.004, 0.0, 0.002, 0.01, 0.05])
def test_markers_on_a_limb_match_the_twin(offset):
    # d = radius + r_m + offset: just inside (rho shrinks), on the limb, just off it.
    rng = np.random.default_rng(17)
    pos, start, end, radius = random_body(rng, n_markers=3)
    for f in range(2):
        for m in range(3):
            s = m % 3
            pos[f, m] = on_limb(rng, start[f, s], end[f, s], radius[s] + R_M + offset)
    seg = segs(start, end, radius, 3)
    fast = count_segment_shadows(pos, R_M, seg, SURFACES)
    assert_same(fast, twin.count_segment_shadows(pos, R_M, seg, SURFACES))
    # Seen from the limb, the shadow covers a good part of the room.
    assert sum(int(c.sum()) for c in fast) > 0.2 * sum(c.size for c in fast)


@pytest.mark.twins
def test_segments_parallel_to_walls_degenerate_and_to_the_ceiling_match_the_twin():
    rng = np.random.default_rng(5)
    pos = np.array([[[1.0, 0.75, 0.2], [0.4, 0.4, 0.5], [1.6, 1.1, 0.05], [1.0, 0.75, 0.95]]])
    start = np.array(
        [
            [
                [0.5, 0.75, 0.6],  # parallel to the floor, the ceiling and the y walls
                [1.2, 0.3, 0.2],  # vertical: parallel to all four walls
                [1.0, 0.75, 0.5],  # degenerate: a ball
                [0.2, 0.2, 0.3],  # parallel to the x walls
            ]
        ]
    )
    end = start.copy()
    end[0, 0, 0] = 1.5
    end[0, 1, 2] = 0.9
    end[0, 3, 1] = 1.3
    radius = np.array([0.1, 0.06, 0.08, 0.05])
    seg = segs(start, end, radius, 4)
    fast = count_segment_shadows(pos, R_M, seg, SURFACES)
    assert_same(fast, twin.count_segment_shadows(pos, R_M, seg, SURFACES))
    names = [s.name for s in SURFACES]
    # Marker 0 sits under the horizontal bar: its shadow reaches the ceiling.
    assert fast[names.index("ceiling")].sum() > 0
    del rng


@pytest.mark.twins
def test_capsules_crossing_a_wall_and_markers_next_to_the_wall_match_the_twin():
    # The plane passes between the marker and the capsule or through the capsule: the
    # columns in front of the capsule are trimmed by the predicate.
    pos = np.array([[[0.3, 0.75, 0.03], [1.0, 0.02, 0.5], [1.9, 0.7, 0.5]]])
    start = np.array([[[0.1, 0.5, 0.02], [0.8, -0.05, 0.2], [1.95, 0.3, 0.3]]])
    end = np.array([[[0.6, 1.0, 0.02], [1.3, 0.05, 0.8], [1.98, 1.2, 0.6]]])
    seg = segs(start, end, [0.05, 0.08, 0.1], 3)
    fast = count_segment_shadows(pos, R_M, seg, SURFACES)
    assert_same(fast, twin.count_segment_shadows(pos, R_M, seg, SURFACES))


@pytest.mark.twins
@pytest.mark.parametrize("lateral", [0.0, 0.02, 0.06])
def test_markers_beyond_an_end_cap_match_the_twin(lateral):
    # M within rho of the axis line, beyond an end: no tangent planes through M.
    rng = np.random.default_rng(int(lateral * 100))
    a = np.array([0.6, 0.5, 0.4])
    b = np.array([1.1, 0.8, 0.6])
    w = (b - a) / np.linalg.norm(b - a)
    across = np.cross(w, [0.0, 0.0, 1.0])
    across /= np.linalg.norm(across)
    pos = np.array([[b + (0.08 + R_M + 0.01) * w + lateral * across, a - 0.2 * w + lateral * across]])
    seg = segs([[a]], [[b]], [0.08], 2)
    fast = count_segment_shadows(pos, R_M, seg, SURFACES)
    assert_same(fast, twin.count_segment_shadows(pos, R_M, seg, SURFACES))
    assert sum(int(c.sum()) for c in fast) > 0
    del rng


@pytest.mark.twins
def test_markers_on_the_lattice_of_cell_centres_match_the_twin():
    # Markers sharing coordinates with cell centres: segments to some centres run
    # exactly along an axis or start at the centre itself; a surface of no cells.
    floor = SURFACES[[s.name for s in SURFACES].index("floor")]
    wall = next(s for s in SURFACES if abs(s.normal[0]) > 0.5)
    fc = twin.cell_centres(floor)
    wc = twin.cell_centres(wall)
    x, y = fc[7, 11, 0], fc[7, 11, 1]
    z = wc[4, 5][2]
    pos = np.array([[[x, y, z], fc[3, 4], [x, y, 0.5]]])
    empty = Surface("none", origin=(0, 0, 0), u=(1, 0, 0), v=(0, 1, 0), cell=0.05, shape=(0, 4))
    surfaces = list(SURFACES) + [empty]
    seg = segs([[[x + 0.1, y - 0.1, 0.2], [0.1, 0.1, 0.05]]], [[[x + 0.1, y + 0.2, 0.25], [0.3, 0.2, 0.1]]], [0.05, 0.04], 3)
    assert_same(count_segment_shadows(pos, R_M, seg, surfaces), twin.count_segment_shadows(pos, R_M, seg, surfaces))
    obstacles = [
        Obstacle("box", "box", lo=(x - 0.2, y - 0.2, 0.0), hi=(x + 0.2, y + 0.2, 0.1)),
        Obstacle("pillar", "cylinder", lo=(x - 0.1, y - 0.1, 0.0), hi=(x + 0.1, y + 0.1, 0.3), radius=0.1),
        Obstacle("rail", "cylinder", lo=(0.0, y - 0.05, z - 0.33), hi=(2.0, y + 0.05, z - 0.23), radius=0.05, axis=0),
    ]
    slow, _ = twin.count_obstacle_shadows(pos, obstacles, surfaces)
    assert_same(count_obstacle_shadows(pos, R_M, obstacles, surfaces), slow)


@pytest.mark.twins
@pytest.mark.parametrize("radius", [0.125, 0.25])
def test_marker_beside_a_short_capsule_matches_the_twin(radius):
    # Found by Hypothesis: M within rho of the axis line and inside the capsule's
    # bounding sphere (the cone over the capsule bounded by a half-space).
    pos = np.array([[[1.0, 0.75, 0.5]]])
    seg = segs([[[1.0, 1.125, 0.75]]], [[[1.0, 0.9375, 0.5]]], [radius], 1)
    fast = count_segment_shadows(pos, R_M, seg, SURFACES)
    assert_same(fast, twin.count_segment_shadows(pos, R_M, seg, SURFACES))


@pytest.mark.twins
def test_nan_frames_and_markers_match_the_twin():
    rng = np.random.default_rng(3)
    pos, start, end, radius = random_body(rng, n_frames=3)
    pos[1, 2] = np.nan
    start[2, 1] = np.nan
    end[0, 0, 1] = np.nan
    seg = segs(start, end, radius, 4)
    assert_same(count_segment_shadows(pos, R_M, seg, SURFACES), twin.count_segment_shadows(pos, R_M, seg, SURFACES))


#: A 6 x 5 x 3 m room of 10 cm cells: walls and ceiling far beyond the body, where the
#: kernel takes its rows from the chords of the cone over the capsule without testing.
BIG_ROOM = Box(np.array([0.0, 0.0, 0.0]), np.array([6.0, 5.0, 3.0])).surfaces(0.1)


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(4))
def test_capsules_far_from_the_surfaces_match_the_twin(seed):
    # A body in the middle of a large room, markers on and off the limbs: most rows lie
    # beyond the capsule and skip the checks; rows near a tie must still take them.
    rng = np.random.default_rng(100 + seed)
    pos = rng.uniform([2.5, 2.0, 0.6], [3.5, 3.0, 1.8], (2, 6, 3))
    start = rng.uniform([2.5, 2.0, 0.6], [3.5, 3.0, 1.8], (2, 4, 3))
    end = start + rng.normal(0, 0.3, (2, 4, 3))
    radius = rng.uniform(0.03, 0.14, 4)
    for f in range(2):
        for m in range(3):
            pos[f, m] = on_limb(rng, start[f, m], end[f, m], radius[m] + R_M + rng.uniform(0.001, 0.05))
    seg = segs(start, end, radius, 6)
    fast = count_segment_shadows(pos, R_M, seg, BIG_ROOM)
    assert_same(fast, twin.count_segment_shadows(pos, R_M, seg, BIG_ROOM))
    assert sum(int(c.sum()) for c in fast) > 0


def random_obstacles(rng, case):
    lo = rng.uniform([0.2, 0.2, 0.0], [1.5, 1.0, 0.6])
    hi = lo + rng.uniform(0.05, 0.5, 3)
    if case % 2 == 0:
        lo[2] = 0.0  # standing on the floor
    axis = case % 3
    r = float(min(np.delete(hi - lo, axis)) / 2)
    centre = (lo + hi) / 2
    clo, chi = lo.copy(), hi.copy()
    for j in range(3):
        if j != axis:
            clo[j], chi[j] = centre[j] - r, centre[j] + r
    return [Obstacle("box", "box", lo, hi), Obstacle("cyl", "cylinder", clo, chi, radius=r, axis=axis)]


@pytest.mark.twins
@pytest.mark.parametrize("case", range(6))
def test_random_obstacles_match_the_twin(case):
    rng = np.random.default_rng(100 + case)
    pos = rng.uniform([0.1, 0.1, 0.05], [1.9, 1.4, 0.95], (2, 4, 3))
    obstacles = random_obstacles(rng, case)
    slow, inside = twin.count_obstacle_shadows(pos, obstacles, SURFACES)
    assert_same(count_obstacle_shadows(pos, R_M, obstacles, SURFACES), slow)
    assert list(samples_inside(pos, obstacles)) == inside


@pytest.mark.twins
def test_obstacles_touching_walls_and_markers_on_their_faces_match_the_twin():
    obstacles = [
        Obstacle("stairs", "box", lo=(0.0, 0.0, 0.0), hi=(0.6, 0.5, 0.4)),  # in a corner
        Obstacle("bar", "cylinder", lo=(0.95, 0.0, 0.6), hi=(1.05, 1.5, 0.7), radius=0.05, axis=1),
        Obstacle("pillar", "cylinder", lo=(1.5, 1.0, 0.0), hi=(1.8, 1.3, 1.0), radius=0.15, axis=2),
    ]
    pos = np.array(
        [
            [
                [0.3, 0.25, 0.4],  # on the stairs' top face
                [0.6, 0.7, 0.2],  # beside the stairs
                [1.0, 0.75, 0.7],  # on top of the bar (wall to wall)
                [1.65, 0.9, 0.5],  # next to the pillar
                [1.65, 1.15, 0.5],  # inside the pillar
            ]
        ]
    )
    slow, inside = twin.count_obstacle_shadows(pos, obstacles, SURFACES)
    assert inside == [0, 0, 1]
    assert_same(count_obstacle_shadows(pos, R_M, obstacles, SURFACES), slow)


# ----------------------------------------------------------------------------------------
# Laws

coords = st.floats(0.2, 1.8, allow_nan=False)
small = st.floats(0.01, 0.2, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(
    m=st.tuples(coords, coords.map(lambda x: x * 0.75), coords.map(lambda x: x / 2)),
    a=st.tuples(coords, coords.map(lambda x: x * 0.75), coords.map(lambda x: x / 2)),
    b=st.tuples(coords, coords.map(lambda x: x * 0.75), coords.map(lambda x: x / 2)),
    r=small,
    grow=small,
)
def test_capsule_shadows_swap_ends_and_grow_with_the_radius(m, a, b, r, grow):
    # (A marker of radius 0 on the capsule would make every centre behind it a tie.)
    pos = np.array([[m]])
    one = count_segment_shadows(pos, R_M, segs([[a]], [[b]], [r], 1), SURFACES)
    swapped = count_segment_shadows(pos, R_M, segs([[b]], [[a]], [r], 1), SURFACES)
    assert_same(one, swapped)
    bigger = count_segment_shadows(pos, R_M, segs([[a]], [[b]], [r + grow], 1), SURFACES)
    for x, y in zip(one, bigger):
        assert np.all(x <= y) and set(np.unique(x)) <= {0, 1}


@settings(max_examples=30, deadline=None)
@given(
    m=st.tuples(coords, coords.map(lambda x: x * 0.75), coords.map(lambda x: x / 2)),
    lo=st.tuples(coords, coords.map(lambda x: x * 0.75), coords.map(lambda x: x / 2)),
    size=st.tuples(small, small, small),
)
def test_box_shadow_contains_that_of_a_box_inside_it(m, lo, size):
    lo = np.array(lo)
    hi = lo + np.array(size)
    inner = Obstacle("inner", "box", lo + 0.25 * (hi - lo), hi - 0.25 * (hi - lo))
    outer = Obstacle("outer", "box", lo, hi)
    pos = np.array([[m]])
    if outer.contains(pos).any():
        return
    a = count_obstacle_shadows(pos, 0.0, [inner], SURFACES)
    b = count_obstacle_shadows(pos, 0.0, [outer], SURFACES)
    both = count_obstacle_shadows(pos, 0.0, [inner, outer], SURFACES)
    for x, y, z in zip(a, b, both):
        assert np.all(x <= y)
        np.testing.assert_array_equal(z, x + y)


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(3))
def test_markers_inside_the_cylinder_beyond_an_end_cap_match_the_twin(seed):
    # M within rho of the axis line beyond either end, near and far from the cap, and
    # balls (segments of no length): the cone over the capsule is that over one end's
    # ball, whose chords the rows far from M take without testing.
    rng = np.random.default_rng(40 + seed)
    a = rng.uniform([2.0, 1.8, 1.0], [4.0, 3.2, 1.8], (1, 4, 3))
    b = a + rng.normal(0, 0.25, (1, 4, 3))
    b[0, 3] = a[0, 3]
    radius = rng.uniform(0.04, 0.12, 4)
    pos = np.empty((1, 8, 3))
    for s in range(4):
        w = b[0, s] - a[0, s]
        w = w / np.linalg.norm(w) if np.linalg.norm(w) > 0 else np.array([0.0, 0.0, 1.0])
        across = np.cross(w, rng.normal(size=3))
        across /= np.linalg.norm(across)
        for k, (end, sign) in enumerate(((b[0, s], 1.0), (a[0, s], -1.0))):
            lateral = rng.uniform(0.0, 0.9) * (radius[s] - R_M)
            pos[0, 2 * s + k] = end + sign * rng.uniform(0.1, 0.6) * w + lateral * across
    seg = segs(a, b, radius, 8)
    for surfaces in (SURFACES, BIG_ROOM):
        fast = count_segment_shadows(pos, R_M, seg, surfaces)
        assert_same(fast, twin.count_segment_shadows(pos, R_M, seg, surfaces))
    assert sum(int(c.sum()) for c in fast) > 0


@pytest.mark.twins
def test_marker_of_radius_zero_on_the_side_of_a_limb_matches_the_twin_off_the_ties():
    # r_m = 0 within the radius of the axis: rho = d puts M on the capsule's surface,
    # alongside the axis segment, where the cone over the capsule is a half-space.  The
    # centres whose segment from M only grazes the capsule at M are ties (closest
    # approach exactly rho), decided by rounding; the kernel must agree with the twin on
    # every centre where the twin and the kernel's own predicate agree, and the floor
    # under the limb is hidden outright.
    from camplace.mapping.raster._shadow_kernel import _capsule_hit
    from camplace.mapping.raster.shadows import segment_shadows

    a = np.array([0.6, 0.5, 0.4])
    b = np.array([1.2, 0.9, 0.5])
    m = 0.5 * (a + b) + [0.0, 0.0, 0.06]
    seg = segs([[a]], [[b]], [0.1], 1)
    fast = count_segment_shadows(np.array([[m]]), 0.0, seg, SURFACES)
    slow = twin.count_segment_shadows(np.array([[m]]), 0.0, seg, SURFACES)
    prm = segment_shadows(np.array([[m]]), np.zeros(1), seg)[1][0]
    for counts, ref, surface in zip(fast, slow, SURFACES):
        centres = twin.cell_centres(surface)
        hit = np.array(
            [[_capsule_hit(*centres[r, c], prm) for c in range(centres.shape[1])] for r in range(centres.shape[0])], dtype=np.int64
        ).reshape(counts.shape)
        agreed = hit == ref
        np.testing.assert_array_equal(counts[agreed], ref[agreed])
        if surface.name == "floor":
            assert agreed.all() and ref.all()


# ----------------------------------------------------------------------------------------
# The plain reference kernel the benchmark times the shadow kernel against


def _reference():
    """benchmarks/reference_shadow_scanline.py (on pytest's pythonpath), imported when first
    needed."""
    import reference_shadow_scanline

    return reference_shadow_scanline


def test_reference_shadow_kernel_counts_like_camplace():
    # benchmarks/bench_shadows.py times the shadow layers against this kernel and asserts
    # the same counts on the whole trial; here on random capsules (markers on limbs and
    # beyond end caps included) and obstacles, unchecked and checked.
    from camplace.mapping.raster.shadows import obstacle_shadows, segment_shadows

    reference = _reference()
    rng = np.random.default_rng(31)
    for surfaces in (SURFACES, BIG_ROOM):
        pos, start, end, radius = random_body(rng, n_frames=3, n_markers=6, n_segments=4)
        if surfaces is BIG_ROOM:
            shift = np.array([2.2, 2.0, 0.8])
            pos, start, end = pos + shift, start + shift, end + shift
        for f in range(3):
            pos[f, 0] = on_limb(rng, start[f, 0], end[f, 0], radius[0] + R_M + 0.01)
            w = end[f, 1] - start[f, 1]
            pos[f, 1] = start[f, 1] - rng.uniform(0.05, 0.3) * w / np.linalg.norm(w)
        seg = segs(start, end, radius, 6)
        kinds, prm = segment_shadows(pos, np.full(6, R_M), seg)
        fast = count_segment_shadows(pos, R_M, seg, surfaces)
        for checked in (False, True):
            counts, visited, intervals = reference.count_shadows_reference(kinds, prm, surfaces, checked=checked)
            assert_same(counts, fast)
            assert visited >= intervals > 0
    for case in range(6):
        pos = rng.uniform([0.1, 0.1, 0.05], [1.9, 1.4, 0.95], (2, 4, 3))
        obstacles = random_obstacles(rng, case)
        kinds, prm = obstacle_shadows(pos, obstacles)
        fast = count_obstacle_shadows(pos, R_M, obstacles, SURFACES)
        assert_same(reference.count_shadows_reference(kinds, prm, SURFACES)[0], fast)


@pytest.mark.realdata
def test_reference_shadow_kernel_counts_like_camplace_on_real_frames(real_data):
    from camplace.body import segments_for
    from camplace.io.c3d import load_trial
    from camplace.mapping.raster.shadows import segment_shadows
    from camplace.model import Body

    path = real_data / "cgm2-web-report-uploader/TestFiles/ClinicalGaitExample/Gait - CGM2 1.c3d"
    if not path.exists():
        pytest.skip(f"{path} not found")
    trial = load_trial(path, frames=slice(100, 104))
    pos = np.asarray(trial.positions)
    radius = np.broadcast_to(np.asarray(trial.radius, float), pos.shape[1:2])
    seg = segments_for(trial, Body())
    surfaces = Box((-4.5, -3.9, -0.1), (5.5, 4.1, 2.9)).surfaces(0.02)
    kinds, prm = segment_shadows(pos, np.asarray(radius, float), seg)
    counts, _, intervals = _reference().count_shadows_reference(kinds, prm, surfaces)
    assert intervals > 100_000
    assert_same(counts, count_segment_shadows(pos, radius, seg, surfaces))
