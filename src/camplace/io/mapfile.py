"""The occlusion map file (``occlusion.npz``): one documented NumPy archive.

Readable without camplace::

    import numpy as np
    z = np.load("maps/occlusion.npz")
    counts = z["floor/counts"]                 # int64 (rows, cols)
    origin, u, v, cell = z["floor/origin"], z["floor/u"], z["floor/v"], z["floor/cell"]
    # centre of cell (row, col): origin + (col + 0.5) * cell * u + (row + 0.5) * cell * v

Arrays, for each surface NAME listed in ``surfaces``:

``NAME/counts`` int64 (rows, cols)
    events at the cell centre, summed over the counted layers and the trials.
``NAME/occlusion`` float64 (rows, cols)
    the weighted (and optionally frame-normalised) composite that is drawn and optimised;
    written only when it differs from ``NAME/counts`` (weighted or normalised maps, from
    format 3 on): otherwise it is ``counts`` as float64.
``NAME/layers/KIND`` int64 (rows, cols), for each layer KIND the map holds
    (``merges``, ``body``, ``facing``, ``obstacles``): that layer's events; ``NAME/counts`` is the sum
    of the counted ones (``layers``).
``NAME/layer_occlusion/KIND`` float64 (rows, cols)
    that layer's weighted composite; written only when it differs from the layer's
    counts (weighted or normalised maps).
``NAME/origin``, ``NAME/u``, ``NAME/v`` float64 (3,); ``NAME/cell`` float64 scalar [m].

Metadata: ``surfaces`` (names, drawing order), ``trials``, ``trial_sources``,
``trial_frames`` (int64), ``trial_weights``, ``frames`` (total frames, int64),
``marker_radius`` [m], ``n_cones``, ``normalised`` (bool), ``up`` (axis letter),
``room`` (2, 3) lo/hi corners [m], ``volume`` (2, 3) or empty, ``path`` (n, 3) movement
centroid path [m], ``layers`` (the counted layers), ``held_layers`` (every layer
stored), ``trial_body`` (body template of each trial), ``notes``, ``format`` (3) and
``version`` (camplace version).  A file without ``layers`` (format 1) holds the merges
layer only: its ``counts`` are read as that layer.
All arrays are plain (no pickles): ``np.load(..., allow_pickle=False)`` works.  The
archive is a zip of ``.npy`` members as ``np.savez`` writes them, deflated at level 1
(:data:`COMPRESSLEVEL`): about the disk's speed, against 6x slower for
``np.savez_compressed``'s level 6 (docs/design-notes.md, section 11).
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from camplace import __version__
from camplace.errors import CamplaceError
from camplace.io.atomic import atomic_path
from camplace.model import LAYERS, Box, OcclusionMap, Surface, SurfaceMap

#: 3: ``NAME/occlusion`` only where it differs from ``NAME/counts``; 2: layers
#: (``NAME/layers/KIND``); files of formats 1 (no layers) and 2 still load.
FORMAT = 3

#: The archive's deflate level: 1 writes the bundled example's 59 MB of arrays in about
#: 0.4 s (8 MB on disk), level 6 (``np.savez_compressed``) in 2.6 s (10 MB), none
#: (stored) in 0.1 s (40 MB).
COMPRESSLEVEL = 1


class MapFileError(CamplaceError):
    """An occlusion map file cannot be read."""


def map_arrays(omap: OcclusionMap) -> dict[str, np.ndarray]:
    """The arrays written to ``occlusion.npz`` (see the module docstring)."""
    out: dict[str, np.ndarray] = {}
    for name, smap in omap.surfaces.items():
        s = smap.surface
        out[f"{name}/counts"] = np.asarray(smap.counts, dtype=np.int64)
        if not np.array_equal(smap.occlusion, smap.counts):
            out[f"{name}/occlusion"] = np.asarray(smap.occlusion, dtype=np.float64)
        out[f"{name}/origin"] = s.origin
        out[f"{name}/u"] = s.u
        out[f"{name}/v"] = s.v
        out[f"{name}/cell"] = np.float64(s.cell)
        for kind, layer in smap.layers.items():
            out[f"{name}/layers/{kind}"] = np.asarray(layer, dtype=np.int64)
            occ = smap.layer_occlusion[kind]
            if not np.array_equal(occ, layer):
                out[f"{name}/layer_occlusion/{kind}"] = np.asarray(occ, dtype=np.float64)
    out["surfaces"] = np.array(list(omap.surfaces), dtype=str)
    out["trials"] = np.array([t[0] for t in omap.trials], dtype=str)
    out["trial_sources"] = np.array([t[1] for t in omap.trials], dtype=str)
    out["trial_frames"] = np.array([t[2] for t in omap.trials], dtype=np.int64)
    out["trial_weights"] = np.array([t[3] for t in omap.trials], dtype=np.float64)
    out["frames"] = np.int64(sum(t[2] for t in omap.trials))
    out["marker_radius"] = np.float64(omap.marker_radius)
    out["n_cones"] = np.int64(omap.n_cones)
    out["normalised"] = np.bool_(omap.normalised)
    out["up"] = np.array(omap.up)
    out["room"] = np.stack([omap.room.lo, omap.room.hi]) if omap.room is not None else np.zeros((0, 3))
    out["volume"] = np.stack([omap.volume.lo, omap.volume.hi]) if omap.volume is not None else np.zeros((0, 3))
    out["path"] = omap.path if omap.path is not None else np.zeros((0, 3))
    out["layers"] = np.array(list(omap.layers), dtype=str)
    out["held_layers"] = np.array(list(omap.held_layers), dtype=str)
    out["trial_body"] = np.array(list(omap.body), dtype=str)
    out["notes"] = np.array(list(omap.notes), dtype=str)
    out["format"] = np.int64(FORMAT)
    out["version"] = np.array(omap.version or __version__)
    return out


def save_map(omap: OcclusionMap, path) -> Path:
    """Write ``omap`` to ``path`` (an ``.npz`` archive), atomically."""
    path = Path(path)
    with atomic_path(path, suffix=".npz") as tmp:
        write_npz(tmp, map_arrays(omap))
    return path


def write_npz(path, arrays: dict[str, np.ndarray], compresslevel: int = COMPRESSLEVEL) -> None:
    """``arrays`` as an ``.npz`` archive (what ``np.savez_compressed`` writes: one
    ``KEY.npy`` member each, with its CRC-32), deflated at ``compresslevel``."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=compresslevel, allowZip64=True) as zf:
        for key, a in arrays.items():
            with zf.open(f"{key}.npy", "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.asanyarray(a), allow_pickle=False)


def load_map(path) -> OcclusionMap:
    """Read an occlusion map written by :func:`save_map`."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise MapFileError(f"{path}: no such file") from None
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise MapFileError(f"{path}: not an occlusion map archive ({exc})") from None
    try:
        return _parse(data)
    except KeyError as exc:
        raise MapFileError(f"{path}: missing array {exc.args[0]!r}; expected a camplace occlusion map") from None
    except (_Bad, ValueError) as exc:
        raise MapFileError(f"{path}: {exc}; expected a camplace occlusion map") from None


def _box(a: np.ndarray) -> Box | None:
    return Box(a[0], a[1]) if a.shape == (2, 3) else None


def _parse(data: dict) -> OcclusionMap:
    surfaces = {}
    for name in data["surfaces"].tolist():
        counts = data[f"{name}/counts"]
        surface = Surface(
            name=name,
            origin=data[f"{name}/origin"],
            u=data[f"{name}/u"],
            v=data[f"{name}/v"],
            cell=float(data[f"{name}/cell"]),
            shape=counts.shape,
        )
        occlusion = data.get(f"{name}/occlusion", counts.astype(np.float64))
        if "held_layers" in data:
            kinds = data["held_layers"].tolist()
            layers = {k: data[f"{name}/layers/{k}"] for k in kinds}
            layer_occ = {k: data.get(f"{name}/layer_occlusion/{k}", layers[k].astype(np.float64)) for k in kinds}
            _check_shapes(name, counts.shape, layers, layer_occ)
        else:  # format 1: the paper's map, merges only
            layers, layer_occ = None, None
        # the arrays were just read: the map holds them, not copies
        surfaces[name] = SurfaceMap(
            surface=surface, counts=counts, occlusion=occlusion, layers=layers, layer_occlusion=layer_occ, copy=False
        )
    trials = tuple(
        (str(n), str(s), int(f), float(w))
        for n, s, f, w in zip(data["trials"], data["trial_sources"], data["trial_frames"], data["trial_weights"])
    )
    path = data.get("path")
    layers = tuple(data["layers"].tolist()) if "layers" in data else None
    unknown = [k for k in (layers or ()) + tuple(data.get("held_layers", np.array([], dtype=str)).tolist()) if k not in LAYERS]
    if unknown:
        raise _Bad(f"unknown layer {unknown[0]!r}; expected some of {', '.join(LAYERS)}")
    return OcclusionMap(
        surfaces=surfaces,
        trials=trials,
        marker_radius=float(data["marker_radius"]),
        n_cones=int(data["n_cones"]),
        normalised=bool(data["normalised"]),
        up=str(data["up"]),
        room=_box(data["room"]),
        volume=_box(data["volume"]),
        version=str(data["version"]),
        path=path if path is not None and len(path) else None,
        layers=layers,
        body=tuple(str(b) for b in data.get("trial_body", ())),
        notes=tuple(str(n) for n in data.get("notes", ())),
    )


class _Bad(ValueError):
    """Arrays that do not fit together (turned into a MapFileError naming the file)."""


def _check_shapes(name, shape, layers, layer_occ) -> None:
    for kind in layers:
        for what, a in (("layers", layers[kind]), ("layer_occlusion", layer_occ[kind])):
            if a.shape != shape:
                raise _Bad(f"{name}/{what}/{kind} has shape {a.shape}, {name}/counts {shape}; expected the same")


__all__ = ["save_map", "load_map", "map_arrays", "write_npz", "MapFileError", "FORMAT", "COMPRESSLEVEL"]
