"""The one home of a box's face geometry (model.Face, Box.face/faces, surface_names),
checked against plain formulas written out here, and the modules that use it."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from camplace.model import (
    AXES,
    SURFACE_NAMES_Z_UP,
    Box,
    Camera,
    Lab,
    Mounting,
    OcclusionMap,
    Surface,
    SurfaceMap,
    face_axis,
    surface_names,
    wall_names,
)

BOX = Box([-2.0, -1.5, 0.0], [3.0, 2.5, 2.8])
UPS = ("z", "y", "x")


def plain_level(box: Box, name: str, up: str) -> tuple[int, float]:
    """(axis, plane coordinate) of a face from its name, spelled out."""
    if name == "floor":
        return "xyz".index(up), float(box.lo["xyz".index(up)])
    if name == "ceiling":
        return "xyz".index(up), float(box.hi["xyz".index(up)])
    letter, end = name[0], name[2:]
    i = "xyz".index(letter)
    return i, float(box.lo[i] if end == "min" else box.hi[i])


def box_corners(box: Box) -> np.ndarray:
    return np.array([[(box.lo, box.hi)[c][i] for i, c in enumerate(bits)] for bits in itertools.product((0, 1), repeat=3)])


# ----------------------------------------------------------------------------- names


def test_surface_names_per_up_axis():
    assert surface_names("z") == SURFACE_NAMES_Z_UP == ("floor", "ceiling", "x_min", "x_max", "y_min", "y_max")
    assert surface_names("y") == ("floor", "ceiling", "z_min", "z_max", "x_min", "x_max")
    assert surface_names("x") == ("floor", "ceiling", "y_min", "y_max", "z_min", "z_max")
    for up in UPS:
        assert wall_names(up) == surface_names(up)[2:]
        assert all(w[0] != up for w in wall_names(up))  # the up axis has a floor and a ceiling, no walls


@pytest.mark.parametrize("up", UPS)
def test_names_agree_everywhere(up):
    names = surface_names(up)
    assert tuple(f.name for f in BOX.faces(up)) == names
    assert tuple(s.name for s in BOX.surfaces(0.5, up)) == names
    assert tuple(s.name for s in BOX.surfaces(0.5, up, prefix="volume.")) == tuple("volume." + n for n in names)


@pytest.mark.parametrize("up, name", [("z", "z_min"), ("y", "y_max"), ("z", "wall"), ("z", "volume.floor"), ("x", "")])
def test_unknown_face_names_are_refused(up, name):
    with pytest.raises(ValueError, match=f"not a surface of a {up.upper()}-up box; expected one of floor, ceiling"):
        face_axis(name, up)
    with pytest.raises(ValueError):
        BOX.face(name, up)


# ----------------------------------------------------------------------------- planes and normals


@pytest.mark.parametrize("up", UPS)
def test_each_face_lies_on_its_plane(up):
    corners = box_corners(BOX)
    for face in BOX.faces(up):
        axis, level = plain_level(BOX, face.name, up)
        assert (face.axis, face.level) == (axis, level)
        assert face.side == ("min" if level == BOX.lo[axis] else "max")
        # its four corners are exactly the box's corners on that plane
        mine = np.array([np.array(face.origin) + i * face.length_u * face.u + j * face.length_v * face.v for i in (0, 1) for j in (0, 1)])
        theirs = corners[corners[:, axis] == level]
        assert sorted(map(tuple, mine)) == sorted(map(tuple, theirs))


@pytest.mark.parametrize("up", UPS)
def test_normals_point_into_the_room(up):
    for face in BOX.faces(up):
        axis, level = plain_level(BOX, face.name, up)
        centre_of_face = BOX.centre.copy()
        centre_of_face[axis] = level
        into_room = BOX.centre - centre_of_face
        n = face.inward
        assert np.linalg.norm(n) == 1.0
        assert n @ into_room == pytest.approx(np.linalg.norm(into_room))  # parallel, same sense
        # orthonormal in-plane axes, both perpendicular to the normal
        assert face.u @ face.v == 0 and face.u @ n == 0 and face.v @ n == 0
        # the grid's normal (u x v) is the same line
        surf = face.surface(0.25)
        assert abs(surf.normal @ n) == 1.0


@pytest.mark.parametrize("up", UPS)
def test_in_plane_axes_follow_the_documented_convention(up):
    k = "xyz".index(up)
    e = np.eye(3)
    for face in BOX.faces(up):
        if face.name in ("floor", "ceiling"):
            # the two horizontal axes in right-handed order: u x v is up
            assert np.array_equal(np.cross(face.u, face.v), e[k])
            assert not face.is_wall
        else:
            assert face.is_wall
            assert face.v_axis == k  # rows go up the wall
            assert face.u_axis not in (k, face.axis)  # columns along the other horizontal axis


@pytest.mark.parametrize("up", UPS)
def test_distance_is_positive_in_front_of_the_face(up):
    for face in BOX.faces(up):
        axis, level = plain_level(BOX, face.name, up)
        assert face.distance(BOX.centre) == pytest.approx(BOX.size[axis] / 2)
        # one metre beyond the face, outside the box
        out = BOX.centre.copy()
        out[axis] = level + (1.0 if face.side == "max" else -1.0)
        assert face.distance(out) == pytest.approx(-1.0)
        pts = np.stack([BOX.centre, out])
        assert face.distance(pts).shape == (2,)


@pytest.mark.parametrize("up", UPS)
def test_surface_grids_cover_their_faces(up):
    cell = 0.3  # 5.0 / 0.3 is not whole: the last column overhangs by less than a cell
    for face, surf in zip(BOX.faces(up), BOX.surfaces(cell, up)):
        assert np.array_equal(surf.origin, face.origin)
        ext_u, ext_v = surf.extent
        assert face.length_u <= ext_u < face.length_u + cell
        assert face.length_v <= ext_v < face.length_v + cell
        assert surf == face.surface(cell)


def test_faces_are_hashable_values():
    assert BOX.face("x_min") == Box(BOX.lo, BOX.hi).face("x_min")
    assert len({f for f in BOX.faces("z")} | {f for f in BOX.faces("z")}) == 6


# ----------------------------------------------------------------------------- distance to a grid


def plain_rectangle_distance(surf: Surface, p: np.ndarray) -> float:
    """Distance from p to the nearest point of the grid's rectangle (clamped local coordinates)."""
    ext_u, ext_v = surf.extent
    a = np.clip((p - surf.origin) @ surf.u, 0.0, ext_u)
    b = np.clip((p - surf.origin) @ surf.v, 0.0, ext_v)
    return float(np.linalg.norm(p - (surf.origin + a * surf.u + b * surf.v)))


@pytest.mark.parametrize("up", UPS)
def test_locate_matches_the_nearest_point_of_the_rectangle(up):
    rng = np.random.default_rng(3)
    points = BOX.lo - 1.0 + rng.random((50, 3)) * (BOX.size + 2.0)
    for surf in BOX.surfaces(0.4, up):
        for p in points:
            dist, a, b = surf.locate(p)
            assert dist == pytest.approx(plain_rectangle_distance(surf, p), abs=1e-12)
            assert a == pytest.approx((p - surf.origin) @ surf.u)
            assert b == pytest.approx((p - surf.origin) @ surf.v)


# ----------------------------------------------------------------------------- the unfolded picture

boxes = st.builds(
    lambda lo, size: Box(lo, np.asarray(lo) + np.asarray(size)),
    st.lists(st.floats(-5, 5), min_size=3, max_size=3),
    st.lists(st.floats(0.5, 8), min_size=3, max_size=3),
)


@settings(max_examples=30, deadline=None)
@given(box=boxes, up=st.sampled_from(UPS), uv=st.lists(st.floats(0, 1), min_size=8, max_size=8))
def test_folding_keeps_each_face_flat_and_hinged_on_the_floor(box, up, uv):
    from camplace.render.plots import _fold

    k = AXES.index(up)
    h1 = (k + 1) % 3  # the drawing's x
    uv = np.array(uv).reshape(4, 2)
    for face in box.faces(up):
        pts = np.array(face.origin) + uv[:, :1] * face.length_u * face.u + uv[:, 1:] * face.length_v * face.v
        xy = _fold(pts, face.name, box, up)
        # an unfolding is an isometry on each face: distances on the drawing are distances in the room
        d3 = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
        d2 = np.linalg.norm(xy[:, None] - xy[None], axis=-1)
        assert np.allclose(d2, d3, atol=1e-9)
        if face.is_wall:
            # the wall's bottom edge is drawn on the floor's edge, and the wall lies outside the floor
            bottom = pts.copy()
            bottom[:, k] = box.lo[k]
            assert np.allclose(_fold(bottom, face.name, box, up), _fold(bottom, "floor", box, up))
            col = 0 if face.axis == h1 else 1
            drawn = xy[:, col]
            if face.side == "min":
                assert np.all(drawn <= box.lo[face.axis] + 1e-9)
            else:
                assert np.all(drawn >= box.hi[face.axis] - 1e-9)
    # the ceiling hangs off the top edge of the far wall of the first horizontal axis
    far = box.face(f"{AXES[h1]}_max", up)
    edge = np.array(far.origin) + uv[:, :1] * far.length_u * far.u + far.length_v * far.v
    assert np.allclose(_fold(edge, far.name, box, up), _fold(edge, "ceiling", box, up))


def test_fold_refuses_an_unknown_surface():
    from camplace.render.plots import _fold

    with pytest.raises(ValueError, match="unknown surface 'z_min'"):
        _fold(np.zeros(3), "z_min", BOX, "z")


# ----------------------------------------------------------------------------- users of the faces


@pytest.mark.parametrize("up", UPS)
def test_candidates_sit_setback_in_front_of_their_face(up):
    from camplace.optimise import build_candidates

    setback = 0.15
    lab = Lab(room=BOX, up=up, cell=0.1, mounting=Mounting(surfaces=surface_names(up), spacing=0.5, setback=setback))
    surfs = lab.surfaces()
    omap = OcclusionMap(
        {s.name: SurfaceMap(s, np.zeros(s.shape, np.int64), np.zeros(s.shape)) for s in surfs},
        trials=(),
        marker_radius=0.007,
        n_cones=0,
        up=up,
        room=BOX,
    )
    c = build_candidates(omap, lab)
    assert set(c.surface_names) == set(surface_names(up))
    for i in range(c.n):
        axis, level = plain_level(BOX, c.surface_of(i), up)
        assert abs(c.position[i, axis] - level) == pytest.approx(setback)
    assert np.all(BOX.contains(c.position))


@pytest.mark.parametrize("up", UPS)
def test_installer_offset_and_nearest_wall(up):
    from camplace.optimise import installer_info

    lab = Lab(room=BOX, up=up)
    for name in wall_names(up):
        axis, level = plain_level(BOX, name, up)
        p = BOX.centre.copy()
        p[axis] = level + (0.2 if name.endswith("min") else -0.2)  # 20 cm in front of that wall
        info = installer_info(Camera("c", p), lab)
        assert info["surface"] == name
        assert info["offset_m"] == pytest.approx(0.2)
        assert info["corner"].startswith(name + "/")
