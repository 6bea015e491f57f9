import numpy as np
import pytest

from camplace.io.mapfile import MapFileError, load_map, save_map
from camplace.model import Box, OcclusionMap, SurfaceMap


def _map(cell=0.25, up="z"):
    room = Box([-1.0, -0.5, 0.0], [2.0, 1.5, 2.5])
    volume = Box([0.0, 0.0, 0.0], [1.0, 1.0, 2.0])
    rng = np.random.default_rng(0)
    surfaces = {}
    for s in room.surfaces(cell, up) + volume.surfaces(cell, up, prefix="volume."):
        counts = rng.integers(0, 50, size=s.shape)
        surfaces[s.name] = SurfaceMap(s, counts, counts * 0.5)
    return OcclusionMap(
        surfaces=surfaces,
        trials=(("walk01", "trials/walk01.c3d", 250, 1.0), ("stairs", "trials/stairs.c3d", 120, 0.5)),
        marker_radius=0.007,
        n_cones=12345,
        normalised=True,
        up=up,
        room=room,
        volume=volume,
        path=np.array([[0.0, 0.5, 1.0], [1.0, 0.5, 1.0]]),
    )


def test_round_trip(tmp_path):
    omap = _map()
    path = save_map(omap, tmp_path / "maps" / "occlusion.npz")
    back = load_map(path)
    assert list(back.surfaces) == list(omap.surfaces)
    for name, smap in omap.surfaces.items():
        b = back[name]
        np.testing.assert_array_equal(b.counts, smap.counts)
        assert b.counts.dtype == np.int64
        np.testing.assert_array_equal(b.occlusion, smap.occlusion)
        np.testing.assert_array_equal(b.surface.origin, smap.surface.origin)
        np.testing.assert_array_equal(b.surface.u, smap.surface.u)
        np.testing.assert_array_equal(b.surface.v, smap.surface.v)
        assert b.surface.cell == smap.surface.cell
    assert back.trials == omap.trials
    assert (back.marker_radius, back.n_cones, back.normalised, back.up) == (0.007, 12345, True, "z")
    np.testing.assert_array_equal(back.room.lo, omap.room.lo)
    np.testing.assert_array_equal(back.volume.hi, omap.volume.hi)
    np.testing.assert_array_equal(back.path, omap.path)


def test_archive_is_readable_without_camplace(tmp_path):
    path = save_map(_map(), tmp_path / "occlusion.npz")
    with np.load(path, allow_pickle=False) as z:
        assert z["floor/counts"].dtype == np.int64
        assert z["surfaces"].tolist()[:2] == ["floor", "ceiling"]
        assert int(z["frames"]) == 370
        assert z["x_min/cell"].shape == ()


@pytest.mark.parametrize("up", ["z", "y"])
def test_cell_centres_lie_on_their_surface_and_tile_it(tmp_path, up):
    omap = load_map(save_map(_map(up=up), tmp_path / "occlusion.npz"))
    room = omap.room
    for name, smap in omap.surfaces.items():
        if name.startswith("volume."):
            continue
        s = smap.surface
        centres = s.cell_centres().reshape(-1, 3)
        normal = s.normal
        # on the plane of the surface...
        np.testing.assert_allclose((centres - s.origin) @ normal, 0.0, atol=1e-12)
        # ...which is a face of the room
        k = int(np.argmax(np.abs(normal)))
        assert np.isclose(s.origin[k], room.lo[k]) or np.isclose(s.origin[k], room.hi[k])
        # the cells tile the face: centres are inside it, half a cell from its edges, and
        # the cells' total area equals the face's area (face lengths are whole cells here)
        inside = room.contains(centres, tol=1e-12)
        assert inside.all()
        face_area = np.prod(np.delete(room.size, k))
        assert np.isclose(s.shape[0] * s.shape[1] * s.cell**2, face_area)
        su = (centres - s.origin) @ s.u
        sv = (centres - s.origin) @ s.v
        assert np.isclose(su.min(), s.cell / 2) and np.isclose(sv.min(), s.cell / 2)
        assert len(np.unique(np.round(np.column_stack([su, sv]) / s.cell, 6), axis=0)) == len(centres)
    names = [n for n in omap.surfaces if not n.startswith("volume.")]
    walls = {"z": ["x_min", "x_max", "y_min", "y_max"], "y": ["z_min", "z_max", "x_min", "x_max"]}[up]
    assert names == ["floor", "ceiling"] + walls


def test_missing_and_bad_files(tmp_path):
    with pytest.raises(MapFileError, match=r"nope\.npz: no such file$"):
        load_map(tmp_path / "nope.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(MapFileError, match=r"bad\.npz: not an occlusion map archive"):
        load_map(bad)
    other = tmp_path / "other.npz"
    np.savez(other, a=np.zeros(3))
    with pytest.raises(MapFileError, match=r"other\.npz: missing array 'surfaces'; expected a camplace occlusion map$"):
        load_map(other)


def test_save_is_atomic(tmp_path, monkeypatch):
    target = tmp_path / "occlusion.npz"
    target.write_bytes(b"the user's previous map")

    def boom(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(np.lib.format, "write_array", boom)
    with pytest.raises(RuntimeError):
        save_map(_map(), target)
    assert target.read_bytes() == b"the user's previous map"
    assert [p.name for p in tmp_path.iterdir()] == ["occlusion.npz"]


def test_outputs_get_the_usual_permissions(tmp_path):
    import os

    from camplace.io.atomic import write_text

    umask = os.umask(0o022)
    try:
        write_text(tmp_path / "a.txt", "x")
    finally:
        os.umask(umask)
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o644


def test_occlusion_equal_to_counts_is_not_written_and_reads_back(tmp_path):
    omap = _map()
    unweighted = {n: s for n, s in omap.surfaces.items() if np.array_equal(s.occlusion, s.counts)}
    path = save_map(omap, tmp_path / "occlusion.npz")
    with np.load(path, allow_pickle=False) as z:
        for name in omap.surfaces:
            assert (f"{name}/occlusion" in z.files) == (name not in unweighted)
    back = load_map(path)
    for name, smap in omap.surfaces.items():
        np.testing.assert_array_equal(back[name].occlusion, smap.occlusion)
        assert back[name].occlusion.dtype == np.float64


def test_files_of_np_savez_compressed_still_load(tmp_path):
    """Format 2, as camplace wrote it before: every array, np.savez_compressed."""
    from camplace.io.mapfile import map_arrays

    omap = _map()
    arrays = map_arrays(omap)
    for name, smap in omap.surfaces.items():
        arrays[f"{name}/occlusion"] = np.asarray(smap.occlusion, dtype=np.float64)
    arrays["format"] = np.int64(2)
    old = tmp_path / "old.npz"
    np.savez_compressed(old, **arrays)
    back = load_map(old)
    assert back == load_map(save_map(omap, tmp_path / "new.npz"))
