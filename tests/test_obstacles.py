"""Obstacles outside the shadow kernels: candidates inside them are dropped, cameras
inside them warn, the pictures draw them, samples inside them warn once per obstacle."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from support.twins.obstacle_distance import distance as distance_twin

from camplace.commands.preview import blank_map
from camplace.errors import CamplaceWarning, InfeasibleError
from camplace.io.lab import parse_lab
from camplace.io.layout import parse_layout
from camplace.mapping.room import check_obstacles
from camplace.model import Box, Lab, Mounting, Obstacle, Trial
from camplace.optimise import build_candidates
from camplace.optimise.candidates import obstacle_distance


def cylinder(name, centre, radius, span, axis=2) -> Obstacle:
    lo, hi = np.array(centre, float) - radius, np.array(centre, float) + radius
    lo[axis], hi[axis] = span
    return Obstacle(name, "cylinder", lo, hi, radius=radius, axis=axis)


def make_lab(obstacles=(), setback=0.1, **kw) -> Lab:
    return Lab(
        room=Box([0.0, 0.0, 0.0], [4.0, 3.0, 2.5]),
        cell=0.05,
        obstacles=tuple(obstacles),
        mounting=Mounting(spacing=0.25, setback=setback),
        source="lab.yaml",
        **kw,
    )


def candidates(lab: Lab):
    coarse, blank = blank_map(lab)
    return build_candidates(blank, coarse)


# ----------------------------------------------------------------------------- distance


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_obstacle_distance_matches_the_nearest_point_twin(axis):
    rng = np.random.default_rng(axis)
    shapes = [
        Obstacle("box", "box", [1.0, -0.5, 0.0], [2.2, 0.5, 0.7]),
        cylinder("pillar", [0.5, 1.0, 1.5], 0.3, (0.0, 3.0), axis=axis),
    ]
    points = rng.uniform(-1.0, 3.5, size=(400, 3))
    points[:50] = shapes[0].lo + rng.uniform(0, 1, size=(50, 3)) * (shapes[0].hi - shapes[0].lo)  # inside
    for ob in shapes:
        fast = obstacle_distance(points, ob)
        slow = np.array([distance_twin(p, ob) for p in points])
        np.testing.assert_allclose(fast, slow, atol=1e-12)
        assert np.all(fast[ob.contains(points)] == 0.0)


# ----------------------------------------------------------------------------- candidates


@pytest.mark.parametrize("setback", [0.0, 0.1, 0.3])
def test_candidates_inside_or_within_the_setback_of_an_obstacle_are_dropped(setback):
    stairs = Obstacle("stairs", "box", [0.0, 1.0, 0.0], [0.5, 2.0, 1.2])  # against the x_min wall
    pillar = cylinder("pillar", [3.8, 2.8, 0.0], 0.3, (0.0, 2.5))  # in the x_max / y_max corner
    free, blocked = candidates(make_lab(setback=setback)), candidates(make_lab([stairs, pillar], setback=setback))
    near = np.array([min(distance_twin(p, stairs), distance_twin(p, pillar)) <= setback + 1e-9 for p in free.position])
    assert 0 < near.sum() < len(near)
    np.testing.assert_array_equal(blocked.position, free.position[~near])
    np.testing.assert_array_equal(blocked.cost, free.cost[~near])
    # the stairs take the x_min candidates below 1.2 m between y = 1 and 2 (and, with a
    # setback, those within it of the stairs' edges), and none above 1.2 m + the setback
    gone = free.position[near]
    on_x_min = gone[np.isclose(gone[:, 0], setback)]
    assert len(on_x_min) and np.all(on_x_min[:, 2] <= 1.2 + setback + 1e-9)


def test_a_camera_on_the_face_of_an_obstacle_flush_with_the_wall_is_dropped_without_setback():
    stairs = Obstacle("stairs", "box", [0.0, 1.0, 0.0], [0.5, 2.0, 1.2])
    kept = candidates(make_lab([stairs], setback=0.0)).position
    on_face = (kept[:, 0] == 0.0) & (kept[:, 1] >= 1.0) & (kept[:, 1] <= 2.0) & (kept[:, 2] <= 1.2)
    assert not on_face.any()


def test_when_obstacles_take_every_candidate_the_error_names_the_lab_file_and_obstacles():
    everything = Obstacle("hall-sized crate", "box", [0.0, 0.0, 0.0], [4.0, 3.0, 2.5])
    with pytest.raises(InfeasibleError) as e:
        candidates(make_lab([everything]))
    assert str(e.value) == (
        "lab.yaml: obstacles: no candidate left: every candidate position on x_min, x_max, y_min, y_max is inside "
        "or within mounting.setback (0.1 m) of the obstacles hall-sized crate; expected obstacles that leave some of "
        "mounting.surfaces free (check their extents, or mount cameras on more surfaces)"
    )
    with pytest.raises(InfeasibleError, match=r"^lab\.yaml: obstacles: no candidate left: .* is inside the obstacles"):
        candidates(make_lab([everything], setback=0.0))


# ----------------------------------------------------------------------------- layout files

LAB_TEXT = """\
room: {x: [0, 4], y: [0, 3], z: [0, 2.5]}
obstacles:
  - {name: stairs, box: {x: [0, 0.5], y: [1, 2], z: [0, 1.2]}}
  - {name: pillar, cylinder: {centre: [3.5, 2.5], radius: 0.3, z: [0, 2.5]}}
"""


def test_a_layout_camera_inside_an_obstacle_warns_naming_both():
    lab = parse_lab(LAB_TEXT, "lab.yaml")
    doc = {
        "cameras": [
            {"name": "cam1", "position": [0.2, 1.5, 1.0]},
            {"name": "cam2", "position": [2.0, 0.1, 2.0]},
            {"name": "cam3", "position": [3.5, 2.5, 2.4]},
        ]
    }
    with pytest.warns(CamplaceWarning) as record:
        parse_layout(doc, "layout.yaml", lab)
    assert [str(w.message) for w in record] == [
        "layout.yaml: cameras[0].position: camera 'cam1' is inside obstacle 'stairs' of lab.yaml; move the camera or "
        "check the obstacle's extent",
        "layout.yaml: cameras[2].position: camera 'cam3' is inside obstacle 'pillar' of lab.yaml; move the camera or "
        "check the obstacle's extent",
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parse_layout({"cameras": [doc["cameras"][1]]}, "layout.yaml", lab)  # outside both: silent
        parse_layout(doc, "layout.yaml")  # no lab, no obstacles


# ----------------------------------------------------------------------------- pictures


def _obstacle_patches(fig) -> dict[str, np.ndarray]:
    return {p.get_gid(): np.asarray(p.get_xy()) for ax in fig.axes for p in ax.patches if (p.get_gid() or "").startswith("obstacle:")}


def _same_outline(xy: np.ndarray, expected) -> bool:
    """The polygon's distinct vertices are those expected, in any order."""
    got = {tuple(np.round(v, 9)) for v in xy}
    return got == {tuple(np.round(v, 9)) for v in np.asarray(expected, float)}


def test_the_map_draws_footprints_on_the_floor_and_cross_sections_on_touched_walls_and_ceiling():
    from camplace.render.plots import plot_map

    lab = parse_lab(LAB_TEXT + "  - {name: crate, box: {x: [2, 2.5], y: [1, 1.5], z: [0, 0.5]}}\n", "lab.yaml")
    _, blank = blank_map(lab)
    fig = plot_map(blank, obstacles=lab.obstacles)
    patches = _obstacle_patches(fig)
    assert set(patches) == {
        "obstacle:stairs:floor",
        "obstacle:stairs:x_min",  # stands against the x_min wall
        "obstacle:pillar:floor",
        "obstacle:pillar:ceiling",  # floor to ceiling, touching no wall
        "obstacle:crate:floor",  # in the middle of the room
    }
    assert _same_outline(patches["obstacle:stairs:floor"], [[0, 1], [0.5, 1], [0.5, 2], [0, 2]])
    assert _same_outline(patches["obstacle:crate:floor"], [[2, 1], [2.5, 1], [2.5, 1.5], [2, 1.5]])
    # the x_min wall folds out to x = -height: the stairs' side spans y 1..2, 0..1.2 m up
    assert _same_outline(patches["obstacle:stairs:x_min"], [[0, 1], [0, 2], [-1.2, 2], [-1.2, 1]])
    pillar = patches["obstacle:pillar:floor"]
    np.testing.assert_allclose(np.hypot(pillar[:, 0] - 3.5, pillar[:, 1] - 2.5), 0.3)
    # on the ceiling (seen from below, beyond the x_max wall) x mirrors: 4 + 2.5 + (4 - x)
    ceiling = patches["obstacle:pillar:ceiling"]
    np.testing.assert_allclose(np.hypot(ceiling[:, 0] - (4 + 2.5 + 0.5), ceiling[:, 1] - 2.5), 0.3)
    names = {t.get_text() for ax in fig.axes for t in ax.texts}
    assert {"stairs", "pillar", "crate"} <= names
    assert not _obstacle_patches(plot_map(blank))  # none given, none drawn


def test_a_cylinder_crossing_a_wall_is_drawn_as_its_chord_there():
    from camplace.render.plots import obstacle_outlines

    room = Box([0.0, 0.0, 0.0], [4.0, 3.0, 2.5])
    column = cylinder("column", [0.2, 1.5, 0.0], 0.5, (0.0, 2.0))  # its axis 0.2 m from the x_min wall
    outlines = dict(obstacle_outlines(column, room, "z"))
    assert set(outlines) == {"floor", "x_min"}
    wall = outlines["x_min"]
    half = np.sqrt(0.5**2 - 0.2**2)
    assert np.all(wall[:, 0] == 0.0)
    np.testing.assert_allclose(sorted(set(wall[:, 1])), [1.5 - half, 1.5 + half])
    np.testing.assert_allclose(sorted(set(wall[:, 2])), [0.0, 2.0])
    assert outlines["floor"][:, 0].min() == 0.0  # the footprint is clipped to the room


def test_a_y_up_lab_draws_obstacles_in_x_z():
    from camplace.render.plots import plot_map, plot_top_view

    lab = parse_lab(
        "up: y\nroom: {x: [0, 4], y: [0, 2.5], z: [0, 3]}\nobstacles: [{name: stairs, box: {x: [1, 2], y: [0, 0.7], z: [0, 0.5]}}]",
        "lab.yaml",
    )
    _, blank = blank_map(lab)
    patches = _obstacle_patches(plot_map(blank, obstacles=lab.obstacles))
    assert set(patches) == {"obstacle:stairs:floor", "obstacle:stairs:z_min"}
    # horizontal axes of a Y-up lab are (z, x): drawing x is z, drawing y is x
    assert _same_outline(patches["obstacle:stairs:floor"], [[0, 1], [0.5, 1], [0.5, 2], [0, 2]])
    plan = _obstacle_patches(plot_top_view(lab, []))
    assert _same_outline(plan["obstacle:stairs"], [[0, 1], [0.5, 1], [0.5, 2], [0, 2]])


def test_the_plan_view_draws_each_footprint():
    from camplace.render.plots import plot_top_view

    lab = parse_lab(LAB_TEXT, "lab.yaml")
    patches = _obstacle_patches(plot_top_view(lab, []))
    assert set(patches) == {"obstacle:stairs", "obstacle:pillar"}
    assert _same_outline(patches["obstacle:stairs"], [[0, 1], [0.5, 1], [0.5, 2], [0, 2]])
    xy = patches["obstacle:pillar"]
    np.testing.assert_allclose(np.hypot(xy[:, 0] - 3.5, xy[:, 1] - 2.5), 0.3)


def test_preview_hands_the_labs_obstacles_to_the_picture(tmp_path, monkeypatch):
    import camplace.render.plots
    from camplace.commands.preview import run_preview

    seen = {}

    def spy(omap, path=None, **kw):
        seen.update(kw)

    monkeypatch.setattr(camplace.render.plots, "plot_map", spy)
    lab = parse_lab(LAB_TEXT, "lab.yaml")
    result = run_preview(lab, out=tmp_path / "preview.png")
    assert [o.name for o in seen["obstacles"]] == ["stairs", "pillar"]
    near = [min(distance_twin(p, o) for o in lab.obstacles) for p in result.candidates.position]
    assert min(near) > lab.mounting.setback  # and its candidates leave them out


# ----------------------------------------------------------------------------- samples inside


def make_trial(positions, labels) -> Trial:
    positions = np.asarray(positions, dtype=float)
    return Trial(name="walk01", labels=labels, positions=positions, rate=100.0, frames=np.arange(len(positions)), radius=0.007)


def test_samples_inside_an_obstacle_warn_once_per_obstacle_with_the_markers_and_counts():
    stairs = Obstacle("stairs", "box", [1.0, -0.5, 0.0], [2.2, 0.5, 0.7])
    pillar = cylinder("pillar", [4.0, 2.0, 0.0], 0.3, (0.0, 3.0))
    crate = Obstacle("crate", "box", [-3.0, -3.0, 0.0], [-2.0, -2.0, 1.0])
    n = 10
    p = np.zeros((n, 3, 3))
    p[:, 0] = [1.5, 0.0, 0.1]  # LTOE: inside the stairs in every frame
    p[:, 1] = [0.0, 0.0, 1.0]  # C7: outside everything ...
    p[:4, 1] = [4.1, 2.1, 1.0]  # ... but inside the pillar in 4 frames
    p[:, 2] = [1.6, 0.1, 0.2]  # RTOE: inside the stairs in 3 frames, missing in the others
    p[3:, 2] = np.nan
    p[0, 0] = np.nan  # a gap is never inside
    with pytest.warns(CamplaceWarning) as record:
        counts = check_obstacles(make_trial(p, ("LTOE", "C7", "RTOE")), [stairs, pillar, crate])
    assert counts == {"stairs": {"LTOE": 9, "RTOE": 3}, "pillar": {"C7": 4}}
    assert [str(w.message) for w in record] == [
        "walk01: 12 of 22 samples lie inside obstacle 'stairs': LTOE (9), RTOE (3); they are left out of its "
        "shadow: check the obstacle's extent in the lab file",
        "walk01: 4 of 22 samples lie inside obstacle 'pillar': C7 (4); they are left out of its shadow: check the "
        "obstacle's extent in the lab file",
    ]


def test_no_sample_inside_no_warning_and_many_markers_are_summarised():
    ob = Obstacle("mat", "box", [0.0, 0.0, 0.0], [1.0, 1.0, 1.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_obstacles(make_trial(np.full((3, 2, 3), 2.0), ("A", "B")), [ob]) == {}
        assert check_obstacles(make_trial(np.full((3, 2, 3), 0.5), ("A", "B")), []) == {}
    labels = tuple(f"M{i}" for i in range(9))
    p = np.full((2, 9, 3), 0.5)
    with pytest.warns(
        CamplaceWarning,
        match=r"18 of 18 samples .*: M0 \(2\), M1 \(2\), M2 \(2\), M3 \(2\), M4 \(2\), "
        r"M5 \(2\) and 3 more markers; ",
    ):
        check_obstacles(make_trial(p, labels), [ob])
