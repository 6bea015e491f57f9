"""The 3-D scene of ``camplace view`` as a Plotly figure (plain dicts of traces).

The room's surfaces are ``surface`` traces coloured by the occlusion map on the gray
scale of ``map.png`` (white: no event, black: the map's largest, through the same
``--scale``); each displayed cell is the mean of the map cells under it (the 1 cm
grid is far finer than a browser needs).  Then the mountable bands (dashed outlines, as
on ``map.png``), the exclusion zones (red outlines), the obstacles, the capture volume,
the target, the cameras with their frusta, and the subject's markers and body segments
at one frame, coloured by how many cameras see each marker in that frame.

Traces come in a fixed order (:data:`TRACES`) so that the app can patch one of them
(a camera moved, a new frame) without sending the scene again.
"""

from __future__ import annotations

import math

import numpy as np

from camplace.model import AXES, VOLUME_PREFIX, Box, Camera, Lab, Obstacle, OcclusionMap, horizontal_axes

#: Longest side of a displayed surface [displayed cells]: each shows the mean of a
#: block of map cells.
MAX_DISPLAY_CELLS = 64

#: Gray scale of map.png (matplotlib's ``gray_r``): white at 0, black at the largest.
GRAY = [[0.0, "rgb(255,255,255)"], [1.0, "rgb(0,0,0)"]]

#: Marker colour by how many cameras see it in the frame: 0, 1 (cannot be
#: reconstructed), 2, 3 or more.
SEEING_COLOURS = ("#b2182b", "#ef8a62", "#4d9221", "#1a9850")

#: Length [m] of a frustum drawn for a camera without a field of view (an arrow).
AIM_LENGTH = 1.0

SELECTED = "#e7298a"
CAMERA = "#d62728"
KEPT = "#7f0000"


def block_means(values: np.ndarray, limit: int = MAX_DISPLAY_CELLS) -> tuple[np.ndarray, int]:
    """Mean of ``values`` (rows, cols) over square blocks of ``b`` cells, ``b`` the
    smallest that gives at most ``limit`` blocks a side (partial blocks at the far edges
    average what they hold).  Returns (means, b).

    >>> block_means(np.arange(16.0).reshape(4, 4), 2)[0].tolist()
    [[2.5, 4.5], [10.5, 12.5]]
    """
    v = np.asarray(values, dtype=float)
    b = max(1, math.ceil(max(v.shape) / limit))
    r = math.ceil(v.shape[0] / b)
    c = math.ceil(v.shape[1] / b)
    pad = np.full((r * b, c * b), np.nan)
    pad[: v.shape[0], : v.shape[1]] = v
    with np.errstate(invalid="ignore"):
        return np.nanmean(pad.reshape(r, b, c, b), axis=(1, 3)), b


def display_values(omap: OcclusionMap, layer: str | None, scale: str) -> tuple[dict, float]:
    """Per surface the displayed (block-mean, scaled) occlusion, and the gray scale's top:
    map.png's (the scaled largest occlusion at full resolution; 1 for an empty map)."""
    from camplace.render.plots import scaled

    m = omap if layer in (None, "total") else omap.with_layers((layer,), "layer")
    out = {}
    for name, smap in m.surfaces.items():
        out[name] = scaled(block_means(smap.occlusion)[0], scale)
    top = float(scaled(np.array(m.max_occlusion), scale)) or 1.0
    return out, top


def _surface_trace(smap, values: np.ndarray, top: float, first: bool) -> dict:
    s = smap.surface
    b = math.ceil(max(s.shape) / MAX_DISPLAY_CELLS)
    ext_u, ext_v = s.extent
    r, c = values.shape
    # vertices at the block centres, the outer ones pulled to the surface's edges
    a = np.clip((np.arange(c) + 0.5) * b * s.cell, 0, ext_u)
    bb = np.clip((np.arange(r) + 0.5) * b * s.cell, 0, ext_v)
    a[0], a[-1] = 0.0, ext_u
    bb[0], bb[-1] = 0.0, ext_v
    pts = s.origin + a[None, :, None] * s.u + bb[:, None, None] * s.v
    return {
        "type": "surface",
        "name": smap.name,
        "x": pts[..., 0],
        "y": pts[..., 1],
        "z": pts[..., 2],
        "surfacecolor": values,
        "colorscale": GRAY,
        "cmin": 0.0,
        "cmax": top,
        "showscale": first,
        "colorbar": {"title": {"text": "occlusion"}, "len": 0.5, "thickness": 12},
        "hovertemplate": smap.name + " (%{x:.2f}, %{y:.2f}, %{z:.2f}) m<extra></extra>",
        "lighting": {"ambient": 1.0, "diffuse": 0.0, "specular": 0.0, "fresnel": 0.0},
        "contours": {"x": {"highlight": False}, "y": {"highlight": False}, "z": {"highlight": False}},
    }


def _rect(face, a0, a1, b0, b1, inset=0.01) -> np.ndarray:
    """Corners (5, 3) of the rectangle u in [a0, a1], v in [b0, b1] on ``face``, closed,
    ``inset`` [m] in front of it (so it draws over the surface)."""
    o = np.array(face.origin) + inset * face.inward
    u, v = face.u, face.v
    return np.array([o + a * u + b * v for a, b in ((a0, b0), (a1, b0), (a1, b1), (a0, b1), (a0, b0))])


def _lines(polys) -> dict:
    """x, y, z lists of polylines separated by None (one Scatter3d trace)."""
    xs, ys, zs = [], [], []
    for p in polys:
        p = np.asarray(p, dtype=float)
        xs += p[:, 0].tolist() + [None]
        ys += p[:, 1].tolist() + [None]
        zs += p[:, 2].tolist() + [None]
    return {"x": xs, "y": ys, "z": zs}


def band_outlines(lab: Lab, surfaces) -> list[np.ndarray]:
    """The mountable band of each mountable wall (or the whole surface), as rectangles."""
    out = []
    k = AXES.index(lab.up)
    floor = lab.floor_level
    for name in surfaces:
        if name.startswith(VOLUME_PREFIX):
            continue
        face = lab.room.face(name, lab.up)
        b0, b1 = 0.0, face.length_v
        if lab.mounting.height is not None and face.v_axis == k:
            lo, hi = lab.mounting.height
            b0 = max(0.0, floor + lo - face.origin[k])
            b1 = min(face.length_v, floor + hi - face.origin[k])
        if b1 > b0:
            out.append(_rect(face, 0.0, face.length_u, b0, b1))
    return out


def zone_outlines(lab: Lab) -> list[np.ndarray]:
    """Exclusion zones where they meet the room's walls, floor and ceiling."""
    out = []
    for zone in lab.mounting.exclude:
        for face in lab.room.faces(lab.up):
            if zone.surface and zone.surface != face.name:
                continue
            if not (zone.lo[face.axis] - 1e-9 <= face.level <= zone.hi[face.axis] + 1e-9) and not zone.surface:
                continue
            lo = np.maximum(zone.lo, lab.room.lo)
            hi = np.minimum(zone.hi, lab.room.hi)
            a0, a1 = lo[face.u_axis] - face.origin[face.u_axis], hi[face.u_axis] - face.origin[face.u_axis]
            b0, b1 = lo[face.v_axis] - face.origin[face.v_axis], hi[face.v_axis] - face.origin[face.v_axis]
            if a1 > a0 and b1 > b0:
                out.append(_rect(face, a0, a1, b0, b1, inset=0.015))
    return out


def box_edges(box: Box) -> list[np.ndarray]:
    lo, hi = box.lo, box.hi
    c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    edges = [(0, 1), (0, 2), (0, 4), (1, 3), (1, 5), (2, 3), (2, 6), (3, 7), (4, 5), (4, 6), (5, 7), (6, 7)]
    return [c[[i, j]] for i, j in edges]


def obstacle_mesh(obstacle: Obstacle) -> dict:
    """A closed triangle mesh of a box or cylinder obstacle."""
    if obstacle.kind == "box":
        lo, hi = obstacle.lo, obstacle.hi
        v = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        tri = [
            (0, 1, 3),
            (0, 3, 2),
            (4, 6, 7),
            (4, 7, 5),
            (0, 4, 5),
            (0, 5, 1),
            (2, 3, 7),
            (2, 7, 6),
            (0, 2, 6),
            (0, 6, 4),
            (1, 5, 7),
            (1, 7, 3),
        ]
    else:
        n = 24
        ax = obstacle.axis
        o1, o2 = [a for a in range(3) if a != ax]
        ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
        ring = np.zeros((n, 3))
        ring[:, o1] = obstacle.centre[o1] + obstacle.radius * np.cos(ang)
        ring[:, o2] = obstacle.centre[o2] + obstacle.radius * np.sin(ang)
        bottom, top = ring.copy(), ring.copy()
        bottom[:, ax], top[:, ax] = obstacle.lo[ax], obstacle.hi[ax]
        cb, ct = obstacle.centre.copy(), obstacle.centre.copy()
        cb[ax], ct[ax] = obstacle.lo[ax], obstacle.hi[ax]
        v = np.vstack([bottom, top, cb, ct])
        tri = []
        for i in range(n):
            j = (i + 1) % n
            tri += [(i, j, n + j), (i, n + j, n + i), (2 * n, j, i), (2 * n + 1, n + i, n + j)]
    t = np.array(tri)
    return {
        "type": "mesh3d",
        "name": obstacle.name,
        "x": v[:, 0],
        "y": v[:, 1],
        "z": v[:, 2],
        "i": t[:, 0],
        "j": t[:, 1],
        "k": t[:, 2],
        "color": "#8da0cb",
        "opacity": 0.75,
        "flatshading": True,
        "hovertemplate": obstacle.name + "<extra>obstacle</extra>",
    }


def camera_axes(cam: Camera, aim: np.ndarray, up: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(right, down, optical axis) unit vectors of a camera: its ``rotation``'s columns,
    else aimed at ``aim`` with no roll."""
    if cam.rotation is not None:
        r = np.asarray(cam.rotation, dtype=float)
        return r[:, 0], r[:, 1], r[:, 2]
    z = np.asarray(aim, dtype=float) - cam.position
    n = np.linalg.norm(z)
    z = z / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])
    vert = np.eye(3)[AXES.index(up)]
    x = np.cross(z, vert)
    if np.linalg.norm(x) < 1e-9:  # looking straight up or down
        x = np.eye(3)[horizontal_axes(up)[0]]
    x = x / np.linalg.norm(x)
    return x, np.cross(z, x), z


def frustum(cam: Camera, aim: np.ndarray, up: str, fov_deg) -> list[np.ndarray]:
    """Polylines of the camera's frustum out to its aim point: four edges and the far
    rectangle for a (horizontal, vertical) field of view, a cone's outline for a
    circular one, the optical axis alone without one."""
    x, y, z = camera_axes(cam, aim, up)
    p = cam.position
    dist = float(np.linalg.norm(np.asarray(aim) - p)) or AIM_LENGTH
    axis = [np.array([p, p + dist * z])]
    if fov_deg is None:
        return axis
    if isinstance(fov_deg, (tuple, list)):
        th, tv = (math.tan(math.radians(a) / 2) for a in fov_deg[:2])
        corners = [p + dist * (z + sx * th * x + sy * tv * y) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        return axis + [np.array([p, c]) for c in corners] + [np.array(corners + corners[:1])]
    half = math.radians(min(float(fov_deg), 179.0)) / 2
    t = math.tan(half)
    ang = np.linspace(0, 2 * np.pi, 33)
    ring = [p + dist * (z + t * (math.cos(a) * x + math.sin(a) * y)) for a in ang]
    return axis + [np.array([p, ring[i]]) for i in (0, 8, 16, 24)] + [np.array(ring)]


# ----------------------------------------------------------------------------- the figure

#: Trace order of :func:`scene_figure` after the surfaces: fixed, so the app can patch.
TRACES = ("bands", "zones", "volume", "target", "frusta", "cameras", "segments", "markers")


def static_traces(lab: Lab, omap: OcclusionMap, layer, scale: str, mountable) -> list[dict]:
    """The surfaces, mountable bands, exclusion zones, capture volume and obstacles."""
    values, top = display_values(omap, layer, scale)
    traces = [_surface_trace(omap[name], values[name], top, i == 0) for i, name in enumerate(omap.surfaces)]
    traces.append(
        {
            "type": "scatter3d",
            "mode": "lines",
            "name": "mountable",
            **_lines(band_outlines(lab, mountable)),
            "line": {"color": "#1f78b4", "width": 4, "dash": "dash"},
            "hoverinfo": "skip",
        }
    )
    traces.append(
        {
            "type": "scatter3d",
            "mode": "lines",
            "name": "excluded",
            **_lines(zone_outlines(lab)),
            "line": {"color": "#e31a1c", "width": 5},
            "hoverinfo": "skip",
        }
    )
    vol = box_edges(lab.volume) if lab.volume is not None else []
    traces.append(
        {
            "type": "scatter3d",
            "mode": "lines",
            "name": "capture volume",
            **_lines(vol),
            "line": {"color": "#ff7f0e", "width": 3},
            "hoverinfo": "skip",
        }
    )
    return traces


def camera_traces(cameras, aims, selected: str | None, up: str, fov_deg) -> tuple[dict, dict]:
    """(frusta, cameras) traces."""
    polys = []
    for cam, aim in zip(cameras, aims):
        polys += frustum(cam, aim, up, cam.fov_deg if cam.fov_deg is not None else fov_deg)
    pos = np.array([c.position for c in cameras]).reshape(-1, 3)
    colours = [SELECTED if c.name == selected else (KEPT if c.kept else CAMERA) for c in cameras]
    sizes = [10 if c.name == selected else 7 for c in cameras]
    frusta = {
        "type": "scatter3d",
        "mode": "lines",
        "name": "frusta",
        **_lines(polys),
        "line": {"color": "#e377c2", "width": 3},
        "hoverinfo": "skip",
    }
    cams = {
        "type": "scatter3d",
        "mode": "markers+text",
        "name": "cameras",
        "x": pos[:, 0],
        "y": pos[:, 1],
        "z": pos[:, 2],
        "text": [c.name for c in cameras],
        "textposition": "top center",
        "customdata": [c.name for c in cameras],
        "marker": {"size": sizes, "color": colours, "symbol": "diamond", "line": {"color": "black", "width": 1}},
        "hovertemplate": "%{text} (%{x:.2f}, %{y:.2f}, %{z:.2f}) m<extra>camera: click to select</extra>",
    }
    return frusta, cams


def subject_traces(points: np.ndarray, labels, seeing: np.ndarray, seg_start, seg_end) -> tuple[dict, dict]:
    """(segments, markers) traces at one frame: markers (M, 3) [m] (NaN: missing),
    ``seeing`` (M,) cameras seeing each, body segments' ends (S, 3)."""
    ok = np.all(np.isfinite(points), axis=1)
    colour = [SEEING_COLOURS[min(int(n), 3)] for n in seeing[ok]]
    markers = {
        "type": "scatter3d",
        "mode": "markers",
        "name": "markers",
        "x": points[ok, 0],
        "y": points[ok, 1],
        "z": points[ok, 2],
        "text": [f"{l}: seen by {int(n)}" for l, n in zip(np.asarray(labels, dtype=object)[ok], seeing[ok])],
        "marker": {"size": 3, "color": colour},
        "hovertemplate": "%{text}<extra></extra>",
    }
    polys = []
    if seg_start is not None:
        for a, b in zip(seg_start, seg_end):
            if np.all(np.isfinite(a)) and np.all(np.isfinite(b)):
                polys.append(np.array([a, b]))
    segments = {
        "type": "scatter3d",
        "mode": "lines",
        "name": "body",
        **_lines(polys),
        "line": {"color": "#b15928", "width": 6},
        "hoverinfo": "skip",
    }
    return segments, markers


def hidden_walls(eye: dict, lab: Lab, names) -> set:
    """Surfaces between the viewer and the room, to leave out (a cutaway): those whose
    inward normal points away from the eye (``eye`` as Plotly's ``scene.camera.eye``,
    relative to the scene's centre)."""
    e = np.array([float(eye.get(a, 0.0)) for a in "xyz"])
    out = set()
    for name in names:
        if name.startswith(VOLUME_PREFIX):
            continue
        face = lab.room.face(name, lab.up)
        if float(e @ face.inward) < 0:
            out.add(name)
    return out


def scene_layout(lab: Lab, eye: dict) -> dict:
    size = lab.room.size
    s = size / size.max()
    return {
        "uirevision": "scene",
        "margin": {"l": 0, "r": 0, "t": 0, "b": 0},
        "showlegend": True,
        "legend": {"x": 0.0, "y": 1.0, "bgcolor": "rgba(255,255,255,0.7)"},
        "scene": {
            "aspectmode": "manual",
            "aspectratio": {"x": s[0], "y": s[1], "z": s[2]},
            "xaxis": {"title": {"text": "x [m]"}, "range": [lab.room.lo[0] - 0.05, lab.room.hi[0] + 0.05]},
            "yaxis": {"title": {"text": "y [m]"}, "range": [lab.room.lo[1] - 0.05, lab.room.hi[1] + 0.05]},
            "zaxis": {"title": {"text": "z [m]"}, "range": [lab.room.lo[2] - 0.05, lab.room.hi[2] + 0.05]},
            "camera": {"eye": eye, "up": {a: float(a == lab.up) for a in "xyz"}},
            "dragmode": "orbit",
        },
        "hovermode": "closest",
        "clickmode": "event",
    }
