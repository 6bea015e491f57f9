"""Pictures of occlusion maps (one of the two modules that import matplotlib).

The room is drawn unfolded like the net of a box, as in the paper's Figure 2: the floor in
the middle seen from above, each wall folded out flat around it (its bottom edge on the
floor's edge), and the ceiling, seen from below, folded out from the top edge of the
far wall of the first horizontal axis (``x_max`` for a Z-up lab).  Coordinates on the
drawing are metres: on the floor they are lab coordinates; on a wall, distance from the
floor's edge outwards is height above the floor.

Gray levels follow the paper: white where no cone reaches, black at the largest count.
Functions return a :class:`matplotlib.figure.Figure` built without pyplot, so they work
headless and in notebooks alike.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from camplace.config import schema
from camplace.io.atomic import atomic_path
from camplace.model import AXES, VOLUME_PREFIX, Box, Camera, Lab, Obstacle, OcclusionMap, Zone, horizontal_axes
from camplace.visibility import CAUSES

SCALES = schema.choices("--scale")


def _fold(points: np.ndarray, name: str, box: Box, up: str) -> np.ndarray:
    """Drawing coordinates (n, 2) [m] of points on surface ``name`` of ``box``."""
    p = np.atleast_2d(np.asarray(points, dtype=float))
    k = AXES.index(up)
    h1, h2 = horizontal_axes(up)
    try:
        face = box.face(name.removeprefix(VOLUME_PREFIX), up)
    except ValueError:
        raise ValueError(f"unknown surface {name!r}") from None
    height = p[:, k] - box.lo[k]
    x, y = p[:, h1].copy(), p[:, h2].copy()
    if face.is_wall:
        # Folded out about its bottom edge: height becomes distance outwards from the
        # floor's edge, away from the box.
        out = face.level - face.sign * height
        if face.axis == h1:
            x = out
        else:
            y = out
    elif face.side == "max":
        # The ceiling, seen from below, folded out beyond the far wall of the first
        # horizontal axis (the x_max wall of a Z-up lab).
        x = box.hi[h1] + box.size[k] + (box.hi[h1] - p[:, h1])
    return np.column_stack([x, y])


def _panel(smap, box: Box, up: str):
    """Image (2-D array in drawing orientation) and its extent for one surface."""
    s = smap.surface
    eu, ev = s.extent
    corners = np.array([s.origin, s.origin + eu * s.u, s.origin + ev * s.v])
    c = _fold(corners, s.name, box, up)
    # columns run from corner 0 to 1 on the drawing, rows from 0 to 2; one of them is
    # horizontal on the drawing and the other vertical
    img = smap.occlusion
    if abs(c[1, 0] - c[0, 0]) > abs(c[1, 1] - c[0, 1]):  # columns go along drawing x
        extent = (c[0, 0], c[1, 0], c[0, 1], c[2, 1])
    else:
        img = img.T
        extent = (c[0, 0], c[2, 0], c[0, 1], c[1, 1])
    return img, extent


def _canvas_limits(box: Box, up: str) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) [m] of the unfolded box on the drawing."""
    k = AXES.index(up)
    h1, h2 = horizontal_axes(up)
    height = box.size[k]
    return (
        box.lo[h1] - height,
        box.hi[h1] + height + box.size[h1],
        box.lo[h2] - height,
        box.hi[h2] + height,
    )


def picture_types() -> tuple[str, ...]:
    """The picture file types (suffixes without the dot) the figures can be written as."""
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(FigureCanvasBase.get_supported_filetypes())


def scaled(values: np.ndarray, scale: str) -> np.ndarray:
    """Occlusion values as a map picture's gray scale shows them (``scale``: one of
    :data:`SCALES`)."""
    if scale == "linear":
        return values
    if scale == "sqrt":
        return np.sqrt(values)
    if scale == "log":
        return np.log1p(values)
    raise ValueError(f"scale must be one of {', '.join(SCALES)}, got {scale!r}")


def _draw_box_map(ax, omap: OcclusionMap, box: Box, prefix: str, vmax: float, scale: str, cameras, kinds, overlay=None):
    from matplotlib.patches import Rectangle

    up = omap.up
    for name, smap in omap.surfaces.items():
        if (prefix and not name.startswith(prefix)) or (not prefix and name.startswith(VOLUME_PREFIX)):
            continue
        img, extent = _panel(smap, box, up)
        im = ax.imshow(
            scaled(img, scale),
            origin="lower",
            extent=extent,
            cmap="gray_r",
            vmin=0.0,
            vmax=vmax,
            interpolation="antialiased",
        )
        x0, x1 = sorted(extent[:2])
        y0, y1 = sorted(extent[2:])
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=0.6, ec="0.4"))
        label = name.removeprefix(prefix)
        ax.text((x0 + x1) / 2, y1, label, ha="center", va="bottom", fontsize=8, color="tab:blue")
    h1, h2 = horizontal_axes(up)
    if not prefix and omap.volume is not None:
        v = omap.volume
        ax.add_patch(
            Rectangle(
                (v.lo[h1], v.lo[h2]),
                v.size[h1],
                v.size[h2],
                fill=False,
                ls="--",
                lw=0.8,
                ec="tab:orange",
                label="capture volume",
            )
        )
    if omap.path is not None and len(omap.path) > 1:
        _draw_path(ax, omap.path, h1, h2)
    if overlay is not None and not prefix:
        overlay(ax, box, up)
    for cam, kind in zip(cameras, kinds):
        if not cam.surface or cam.surface.startswith(VOLUME_PREFIX) == (not prefix):
            continue
        xy = _fold(cam.position, cam.surface, box, up)[0]
        solid = kind == "kept"
        ax.plot(
            xy[0],
            xy[1],
            "o",
            ms=9,
            mfc="tab:red" if solid else "none",
            mec="tab:red",
            mew=2,
            label="kept / existing camera" if solid else "recommended camera",
        )
        ax.annotate(cam.name, xy, xytext=(5, 5), textcoords="offset points", fontsize=7, color="tab:red")
    x0, x1, y0, y1 = _canvas_limits(box, up)
    pad = 0.02 * (x1 - x0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + 3 * pad)
    ax.set_aspect("equal")
    ax.set_xlabel(f"{AXES[h1]} [m] (walls folded out flat around the floor)")
    ax.set_ylabel(f"{AXES[h2]} [m]")
    return im


def draw_candidates(ax, positions, surfaces, box: Box, up: str, *, dots: bool = False, **style) -> None:
    """The mountable region: on each surface, the outline of its candidate positions
    (dashed), and with ``dots`` every candidate as a small dot."""
    from matplotlib.patches import Rectangle

    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    surfaces = np.asarray(surfaces)
    colour = style.get("color", "tab:cyan")
    first = True
    for name in dict.fromkeys(surfaces.tolist()):
        xy = _fold(positions[surfaces == name], name, box, up)
        if dots:
            ax.plot(xy[:, 0], xy[:, 1], ".", ms=style.get("ms", 1.0), color=colour, alpha=style.get("alpha", 0.4), zorder=2)
        # half the grid step, so the outline encloses the candidates' patches
        steps = [np.diff(np.unique(np.round(xy[:, a], 6))) for a in (0, 1)]
        pad = 0.5 * min((float(d.min()) for d in steps if len(d)), default=0.05)
        (x0, y0), (x1, y1) = xy.min(axis=0) - pad, xy.max(axis=0) + pad
        ax.add_patch(
            Rectangle(
                (x0, y0),
                x1 - x0,
                y1 - y0,
                fill=False,
                ls="--",
                lw=1.2,
                ec=colour,
                zorder=3,
                label="mountable region (candidates)" if first else None,
            )
        )
        first = False


def zone_rectangles(zone: Zone, box: Box, up: str) -> list[tuple[str, np.ndarray]]:
    """Where a zone crosses the surfaces of ``box``: (surface name, (4, 3) corners)."""
    out = []
    for face in box.faces(up):
        if zone.surface and face.name != zone.surface:
            continue
        k, level = face.axis, face.level
        if not zone.lo[k] - 1e-9 <= level <= zone.hi[k] + 1e-9:
            continue
        lo = np.maximum(zone.lo, box.lo)
        hi = np.minimum(zone.hi, box.hi)
        lo[k] = hi[k] = level
        if np.any(hi < lo):
            continue
        a, b = sorted((face.u_axis, face.v_axis))
        corners = np.array([lo, lo, hi, hi], dtype=float)
        corners[1, a], corners[3, a] = hi[a], lo[a]
        out.append((face.name, corners))
    return out


def draw_zone(ax, zone: Zone, box: Box, up: str) -> None:
    from matplotlib.patches import Polygon

    for name, corners in zone_rectangles(zone, box, up):
        xy = _fold(corners, name, box, up)
        ax.add_patch(Polygon(xy, closed=True, fill=False, hatch="///", ec="tab:purple", lw=1.0, label="no cameras (exclusion)"))
        c = xy.mean(axis=0)
        ax.text(c[0], c[1], zone.name, ha="center", va="center", fontsize=7, color="tab:purple")


#: Points on a cylinder's drawn outline (a polygon that close is a circle on paper).
CIRCLE_POINTS = 72

#: How close [m] an obstacle must come to a surface to be drawn on it (touching it).
TOUCH_TOL = 1e-6

OBSTACLE_COLOUR = "tab:brown"


def _footprint(obstacle: Obstacle, h1: int, h2: int) -> np.ndarray:
    """(n, 2) outline of the obstacle seen from above: (h1, h2) coordinates [m]."""
    lo, hi = obstacle.lo, obstacle.hi
    if obstacle.kind == "cylinder":
        t = np.linspace(0.0, 2 * np.pi, CIRCLE_POINTS, endpoint=False)
        c = obstacle.centre
        return np.column_stack([c[h1] + obstacle.radius * np.cos(t), c[h2] + obstacle.radius * np.sin(t)])
    return np.array([[lo[h1], lo[h2]], [hi[h1], lo[h2]], [hi[h1], hi[h2]], [lo[h1], hi[h2]]])


def obstacle_outlines(obstacle: Obstacle, box: Box, up: str) -> list[tuple[str, np.ndarray]]:
    """Where to draw an obstacle on the surfaces of ``box``: (surface name, (n, 3) outline
    on that surface [m]).

    The floor always gets the footprint (the outline seen from above), clipped to the
    box; the ceiling gets it too when the obstacle reaches the ceiling.  A wall gets the
    obstacle's cross-section in the wall's plane when the obstacle touches or crosses it:
    a box's side, or the chord of a cylinder, over the obstacle's height.
    """
    k = AXES.index(up)
    h1, h2 = horizontal_axes(up)
    out = []
    for face in box.faces(up):
        a, level = face.axis, face.level
        if face.axis == k:
            if face.side == "max" and obstacle.hi[k] < level - TOUCH_TOL:
                continue
            flat = _footprint(obstacle, h1, h2)
            pts = np.empty((len(flat), 3))
            pts[:, h1] = np.clip(flat[:, 0], box.lo[h1], box.hi[h1])
            pts[:, h2] = np.clip(flat[:, 1], box.lo[h2], box.hi[h2])
            pts[:, k] = level
            out.append((face.name, pts))
            continue
        if not obstacle.lo[a] - TOUCH_TOL <= level <= obstacle.hi[a] + TOUCH_TOL:
            continue
        w = h2 if a == h1 else h1  # the wall's horizontal axis
        if obstacle.kind == "cylinder":
            off = level - obstacle.centre[a]
            half = np.sqrt(max(obstacle.radius**2 - off**2, 0.0))
            w_lo, w_hi = obstacle.centre[w] - half, obstacle.centre[w] + half
        else:
            w_lo, w_hi = obstacle.lo[w], obstacle.hi[w]
        w_lo, w_hi = max(w_lo, box.lo[w]), min(w_hi, box.hi[w])
        z_lo, z_hi = max(obstacle.lo[k], box.lo[k]), min(obstacle.hi[k], box.hi[k])
        if w_hi < w_lo or z_hi < z_lo:
            continue
        pts = np.empty((4, 3))
        pts[:, a] = level
        pts[:, w] = [w_lo, w_hi, w_hi, w_lo]
        pts[:, k] = [z_lo, z_lo, z_hi, z_hi]
        out.append((face.name, pts))
    return out


def draw_obstacle(ax, obstacle: Obstacle, box: Box, up: str) -> None:
    """The obstacle's outlines on the unfolded box (see :func:`obstacle_outlines`), each
    a patch with ``gid`` ``obstacle:<name>:<surface>``, and its name on the floor."""
    from matplotlib.patches import Polygon

    for name, outline in obstacle_outlines(obstacle, box, up):
        xy = _fold(outline, name, box, up)
        ax.add_patch(
            Polygon(
                xy,
                closed=True,
                fill=False,
                hatch="\\\\",
                ec=OBSTACLE_COLOUR,
                lw=1.2,
                zorder=4,
                label="obstacle",
                gid=f"obstacle:{obstacle.name}:{name}",
            )
        )
        if box.face(name, up).axis == AXES.index(up) and box.face(name, up).side == "min":
            c = xy.mean(axis=0)
            ax.text(c[0], c[1], obstacle.name, ha="center", va="center", fontsize=7, color=OBSTACLE_COLOUR, zorder=5)


def _draw_path(ax, path: np.ndarray, h1: int, h2: int):
    # one polyline per trial (NaN rows separate trials), arrow at each end: walking direction
    segments = np.split(path, np.flatnonzero(~np.all(np.isfinite(path), axis=1)))
    first = True
    for seg in segments:
        seg = seg[np.all(np.isfinite(seg), axis=1)]
        if len(seg) < 2:
            continue
        ax.plot(seg[:, h1], seg[:, h2], color="tab:green", lw=1.2, label="movement (centroid)" if first else None)
        ax.annotate(
            "",
            xy=(seg[-1, h1], seg[-1, h2]),
            xytext=(seg[-2, h1], seg[-2, h2]),
            arrowprops=dict(arrowstyle="-|>", color="tab:green", lw=1.2, mutation_scale=14),
        )
        first = False


def draw_markers(ax, points, box: Box, up: str) -> None:
    """Marker samples (n, 3) [m] seen from above on the floor and from the side on each
    wall (projected onto it, then folded out with it): green inside ``box``, red outside."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if not len(p):
        return
    inside = box.contains(p)
    for face in box.faces(up):
        if not face.is_wall and face.side == "max":  # the ceiling: the floor shows the footprint
            continue
        q = p.copy()
        q[:, face.axis] = face.level
        xy = _fold(q, face.name, box, up)
        for mask, colour, ms, label in ((inside, "tab:green", 1.0, "marker samples"), (~inside, "tab:red", 2.0, "outside the room")):
            if mask.any():
                ax.plot(xy[mask, 0], xy[mask, 1], ".", ms=ms, color=colour, alpha=0.5, zorder=4, label=label)


def plot_map(
    omap: OcclusionMap,
    path=None,
    *,
    cameras: Sequence[Camera] = (),
    candidates=None,
    zones: Sequence[Zone] = (),
    obstacles: Sequence[Obstacle] = (),
    markers=None,
    scale: str = schema.default("--scale"),
    title: str | None = None,
    dpi: int = 150,
    layer: str | None = None,
):
    """Draw the occlusion map of the room (and of the capture volume, when mapped).

    The total of the layers the map counts (:attr:`OcclusionMap.layers`), or one layer
    alone (``layer=``) on its own gray scale.  When two or more counted layers hold
    events, a row of small panels below the total shows each of them alone, each on its
    own gray scale (:func:`busy_layers`).

    Parameters
    ----------
    omap : OcclusionMap
    path : path-like, optional
        Write the figure there (PNG, SVG or PDF by suffix), atomically.
    cameras : sequence of Camera
        Drawn as circles: solid for ``kept`` (existing) cameras, open for recommended
        ones (the paper's Figure 2 convention).
    candidates : (positions (n, 3), surface names (n,)), optional
        Candidate camera positions, drawn as small dots: the mountable region.
    zones : sequence of Zone
        Exclusion zones (doors, windows), hatched where they cross a room surface.
    obstacles : sequence of Obstacle
        The lab's obstacles: their footprint on the floor (and the ceiling, when they
        reach it) and their cross-section on the walls they touch.
    markers : (n, 3) array, optional
        Marker samples [m] (a sparse sample of the trials): on the floor from above, on
        each wall from the side, red where they lie outside the room.
    scale : {'linear', 'sqrt', 'log'}
        Gray level as a function of the occlusion; ``linear`` is the paper's.
    title : str, optional
    layer : {'merges', 'body', 'facing', 'obstacles'}, optional
        Draw that layer alone (one the map holds).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    if layer is not None:
        omap = omap.with_layers((layer,), "layer")
    if omap.room is None:
        raise ValueError("the map has no room box; cannot unfold it")
    if scale not in SCALES:
        raise ValueError(f"scale must be one of {', '.join(SCALES)}, got {scale!r}")
    has_volume = omap.volume is not None and any(n.startswith(VOLUME_PREFIX) for n in omap.surfaces)
    vmax = float(scaled(np.array(omap.max_occlusion), scale)) or 1.0
    kinds = ["kept" if c.kept else "recommended" for c in cameras]
    boxes = [omap.room] + ([omap.volume] if has_volume else [])
    ratios = [(lim[3] - lim[2]) / (lim[1] - lim[0]) for lim in (_canvas_limits(b, omap.up) for b in boxes)]
    width = 13.0
    panels = busy_layers(omap) if layer is None else ()
    row = ratios[0] / max(1, len(panels)) if panels else 0.0
    fig = Figure(figsize=(width, 1.2 + width * 0.85 * (sum(ratios) + row * 1.15)), layout="constrained")
    if panels:
        grid = fig.add_gridspec(len(boxes) + 1, 1, height_ratios=ratios + [row * 1.15])
        axes = np.array([fig.add_subplot(grid[i, 0]) for i in range(len(boxes))])
        small = grid[len(boxes), 0].subgridspec(1, len(panels))
        for j, kind in enumerate(panels):
            ax = fig.add_subplot(small[0, j])
            alone = omap.with_layers((kind,), "layer")
            top = float(scaled(np.array(alone.max_occlusion), scale)) or 1.0
            _draw_box_map(ax, alone, alone.room, "", top, scale, cameras, kinds)
            ax.set_title(f"{kind} layer alone (own scale, max {alone.max_occlusion:.4g})", fontsize=8)
            ax.set_xticks([])
            ax.set_yticks([])
            if ax.get_legend() is not None:
                ax.get_legend().remove()
    else:
        axes = fig.subplots(len(boxes), 1, squeeze=False, height_ratios=ratios)[:, 0]

    def overlay(ax, box, up):
        if candidates is not None:
            draw_candidates(ax, candidates[0], candidates[1], box, up)
        for zone in zones:
            draw_zone(ax, zone, box, up)
        for obstacle in obstacles:
            draw_obstacle(ax, obstacle, box, up)
        if markers is not None:
            draw_markers(ax, markers, box, up)

    im = _draw_box_map(axes[0], omap, omap.room, "", vmax, scale, cameras, kinds, overlay)
    axes[0].set_title("laboratory volume: floor in the middle, walls folded out, ceiling at the right", fontsize=9)
    if has_volume:
        _draw_box_map(axes[1], omap, omap.volume, VOLUME_PREFIX, vmax, scale, cameras, kinds)
        axes[1].set_title("capture volume surfaces", fontsize=9)
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        unique = dict(zip(labels, handles))
        axes[0].legend(unique.values(), unique.keys(), loc="upper left", fontsize=7, framealpha=0.8)
    bar = fig.colorbar(im, ax=list(axes), shrink=0.6, pad=0.01)
    unit = "cones" if omap.layers == ("merges",) else "events"
    what = f"weighted {unit} per cell" if (omap.normalised or any(t[3] != 1 for t in omap.trials)) else f"{unit} per cell"
    bar.set_label(f"{what} ({scale}; black = most occluded, white = none)")
    if title is None:
        names = ", ".join(t[0] for t in omap.trials[:4]) + (" ..." if len(omap.trials) > 4 else "")
        if layer is not None:
            title = f"Occlusion map, {layer} layer: {names}"
        elif omap.layers == ("merges",):
            title = f"Ray projection occlusion map: {names}  ({omap.n_cones:,} cones)"
        else:
            title = f"Occlusion map ({' + '.join(omap.layers)}): {names}  ({omap.n_cones:,} cones)"
    fig.suptitle(title, fontsize=11)
    if path is not None:
        _save(fig, path, dpi)
    return fig


def busy_layers(omap: OcclusionMap) -> tuple[str, ...]:
    """The counted layers that hold any event, when two or more do (each then gets its
    own panel in :func:`plot_map`); () otherwise (the total is that one layer)."""
    busy = tuple(k for k in omap.layers if any(np.any(s.layers[k]) for s in omap.surfaces.values()))
    return busy if len(busy) > 1 else ()


def plot_top_view(lab: Lab, layouts: Sequence, *, target=None, path=None, dpi: int = 150):
    """Plan view of the room: capture volume, obstacles (their footprints), target and
    each layout's cameras with their lines of sight, so separations can be seen at a glance.

    ``layouts`` is a sequence of :class:`~camplace.model.Layout`; each gets its own colour.
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon, Rectangle

    h1, h2 = horizontal_axes(lab.up)
    room = lab.room
    target = lab.aim_point() if target is None else np.asarray(target, dtype=float)
    fig = Figure(figsize=(6.5, 6.5 * room.size[h2] / room.size[h1] + 0.8), layout="constrained")
    ax = fig.subplots()
    ax.add_patch(Rectangle((room.lo[h1], room.lo[h2]), room.size[h1], room.size[h2], fill=False, lw=1.5, ec="0.2"))
    if lab.volume is not None:
        v = lab.volume
        ax.add_patch(Rectangle((v.lo[h1], v.lo[h2]), v.size[h1], v.size[h2], fill=False, ls="--", ec="tab:orange", label="capture volume"))
    for ob in lab.obstacles:
        xy = _footprint(ob, h1, h2)
        ax.add_patch(
            Polygon(xy, closed=True, fill=False, hatch="\\\\", ec=OBSTACLE_COLOUR, lw=1.2, label="obstacle", gid=f"obstacle:{ob.name}")
        )
        c = xy.mean(axis=0)
        ax.text(c[0], c[1], ob.name, ha="center", va="center", fontsize=7, color=OBSTACLE_COLOUR)
    ax.plot(target[h1], target[h2], "+", color="k", ms=12, mew=2, label="target")
    colours = ["tab:red", "tab:blue", "tab:green", "tab:purple", "tab:brown"]
    for li, layout in enumerate(layouts):
        colour = colours[li % len(colours)]
        for cam in layout.cameras:
            p = cam.position
            aim_at = layout.target if layout.target is not None else target
            if cam.rotation is not None or cam.aim is not None:
                # where it really looks: its optical axis, as long as the way to the target
                axis = cam.optical_axis(aim_at, lab.up)
                end = p + axis * float(np.linalg.norm(np.asarray(aim_at) - p))
                ax.plot([p[h1], end[h1]], [p[h2], end[h2]], "-", color=colour, lw=0.8, alpha=0.6)
            else:
                ax.plot([p[h1], target[h1]], [p[h2], target[h2]], "-", color=colour, lw=0.8, alpha=0.6)
            fov = cam.fov_deg if cam.fov_deg is not None else lab.camera.fov_deg
            if fov is not None:
                _draw_view_wedge(ax, cam, aim_at, fov[0], lab, h1, h2, colour)
            ax.plot(
                p[h1],
                p[h2],
                "o",
                ms=9,
                mec=colour,
                mew=2,
                mfc=colour if cam.kept else "white",
                label=f"{layout.name or 'layout'}" if cam is layout.cameras[0] else None,
            )
            ax.annotate(cam.name, (p[h1], p[h2]), xytext=(6, 6), textcoords="offset points", fontsize=8, color=colour)
    ax.set_aspect("equal")
    pad = 0.05 * max(room.size[h1], room.size[h2])
    ax.set_xlim(room.lo[h1] - pad, room.hi[h1] + pad)
    ax.set_ylim(room.lo[h2] - pad, room.hi[h2] + pad)
    ax.set_xlabel(f"{AXES[h1]} [m]")
    ax.set_ylabel(f"{AXES[h2]} [m]")
    ax.set_title("plan view: cameras and their lines of sight (solid = kept; shaded: horizontal field of view)", fontsize=9)
    ax.legend(loc="best", fontsize=7)
    if path is not None:
        _save(fig, path, dpi)
    return fig


def _draw_view_wedge(ax, cam, target, fov_h: float, lab: Lab, h1: int, h2: int, colour) -> None:
    """The horizontal field of view of a camera in the plan view: a faint wedge about its
    optical axis's heading, as deep as its range (else 1.5 m), roll ignored."""
    from matplotlib.patches import Wedge

    axis = cam.optical_axis(target, lab.up)
    if math.hypot(axis[h1], axis[h2]) < 1e-6:  # looking straight up or down: no heading
        return
    heading = math.degrees(math.atan2(axis[h2], axis[h1]))
    reach = cam.max_range if cam.max_range is not None else lab.camera.max_range
    radius = 1.5 if reach is None else float(reach)
    p = cam.position
    ax.add_patch(
        Wedge((p[h1], p[h2]), radius, heading - fov_h / 2, heading + fov_h / 2, color=colour, alpha=0.08, lw=0, gid=f"view:{cam.name}")
    )


def _save(fig, path, dpi: int) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=str(path).rsplit(".", 1)[-1].lower())


# ----------------------------------------------------------------------------- drop-out bars

#: Bar colours of the paper's Figures 3 and 4: gray = camera contributed (seen),
#: black = it did not (lost); white where the marker is not in the data at all.
BAR_COLOURS = ("white", "0.62", "black")

#: Colour of each cause of loss (:data:`camplace.visibility.CAUSES`) in the predicted bars
#: and the cameras-seeing figure: merged stays the paper's black.
CAUSE_COLOURS = {
    "merged": "black",
    "hidden": "#8c510a",
    "body": "#d95f02",
    "obstacle": "#7570b3",
    "outside": "#74add1",
    "facing": "#1b9e77",
}


def plot_contribution_bars(
    blocks: Sequence,
    x: np.ndarray,
    *,
    xlabel: str,
    breaks: Sequence = (),
    title: str = "",
    causes: Sequence[str] = ("lost",),
    path=None,
    dpi: int = 150,
):
    """Per camera, frame by frame, whether it sees a marker: the bar graph of the paper's
    Figures 3 and 4 (gray = seen / contributed, black = lost / did not, white = the
    marker is not in the data), under a step line of how many cameras see it.

    Parameters
    ----------
    blocks : sequence of (heading, row names, seen (rows, T) bool, valid (T,) bool[, cause (rows, T) int])
        One block of bars per layout (or one for a file's observed mask).  The optional
        cause codes colour the lost samples: 1 + the index in ``causes`` of the cause
        (:meth:`camplace.visibility.Visibility.first_cause`); without them lost is black.
    x : (T,) array_like
        Position of each frame along the time axis (seconds, or frame numbers).
    xlabel : str
    breaks : sequence of (x, label)
        Vertical lines where a new trial starts, with its name.
    title : str
    causes : sequence of str
        Names of the cause codes (:data:`CAUSE_COLOURS` keys; others draw black).
    path : path-like, optional
        Write the figure there (PNG, SVG or PDF by suffix).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    x = np.asarray(x, dtype=float)
    n = len(x)
    step = float(np.median(np.diff(x))) if n > 1 else 1.0
    edges = (x[0] - step / 2, x[-1] + step / 2) if n else (0.0, 1.0)
    rows = [max(1, len(b[1])) for b in blocks]
    heights = [1.6] + [0.28 * r + 0.35 for r in rows]
    fig = Figure(figsize=(11.0, 1.0 + sum(heights)), layout="constrained")
    axes = fig.subplots(len(blocks) + 1, 1, sharex=True, height_ratios=heights, squeeze=False)[:, 0]
    top = axes[0]
    causes = list(causes)
    colours = list(BAR_COLOURS[:2]) + [CAUSE_COLOURS.get(c, BAR_COLOURS[2]) for c in causes]
    cmap = ListedColormap(colours)
    most = 1
    used = set()
    for k, block in enumerate(blocks):
        heading, names, seen, valid = block[:4]
        seen = np.asarray(seen, dtype=bool).reshape(len(names), n)
        valid = np.asarray(valid, dtype=bool).reshape(n)
        cause = np.asarray(block[4]).reshape(len(names), n) if len(block) > 4 else np.ones((len(names), n), dtype=int)
        count = np.where(valid, seen.sum(axis=0), np.nan)
        most = max(most, len(names))
        top.step(x, count, where="mid", lw=1.4, label=str(heading))
        lost_code = 1 + np.clip(cause, 1, len(causes))
        codes = np.where(valid[None, :], np.where(seen, 1, lost_code), 0)
        used.update(int(c) for c in np.unique(codes[codes >= 2]))
        ax = axes[k + 1]
        ax.imshow(
            codes,
            cmap=cmap,
            vmin=-0.5,
            vmax=len(colours) - 0.5,
            aspect="auto",
            interpolation="nearest",
            extent=(edges[0], edges[1], len(names) - 0.5, -0.5),
        )
        ax.set_yticks(range(len(names)), [str(nm) for nm in names], fontsize=8)
        ax.set_ylabel(str(heading), fontsize=8, rotation=0, ha="right", va="center")
        for r in range(1, len(names)):
            ax.axhline(r - 0.5, color="white", lw=1.5)
    top.axhline(2, color="tab:red", lw=0.8, ls="--", label="2 cameras: the fewest that reconstruct")
    top.set_ylim(-0.2, most + 0.4)
    top.set_ylabel("cameras\nseeing it", fontsize=8)
    top.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), fontsize=7, ncol=4, frameon=False)
    for ax in axes:
        for bx, label in breaks:
            ax.axvline(bx - step / 2, color="tab:blue", lw=1.0)
            if ax is top:
                ax.text(bx - step / 2, most + 0.35, f" {label}", fontsize=7, color="tab:blue", va="top")
    axes[-1].set_xlabel(xlabel)
    axes[-1].set_xlim(*edges)
    if len(causes) > 1:  # a legend of the causes that occur
        handles = [Patch(color=colours[1], label="seen")] + [Patch(color=colours[c], label=f"lost: {causes[c - 2]}") for c in sorted(used)]
        axes[-1].legend(handles=handles, loc="upper left", bbox_to_anchor=(0.0, -0.35), fontsize=7, ncol=6, frameon=False)
        key = "gray = seen (camera contributes), coloured = lost, by cause (black: merged), white = marker not in the data"
    else:
        key = "gray = seen (camera contributes), black = lost (does not), white = marker not in the data"
    fig.suptitle(title + "\n" + key, fontsize=10)
    if path is not None:
        _save(fig, path, dpi)
    return fig


def _time_axis(vis) -> tuple[np.ndarray, str, list]:
    """x positions, label and trial breaks for a Visibility (time in one trial, frame
    numbers across several)."""
    if len(vis.trials) == 1:
        return vis.times(), "time [s]", []
    x = np.arange(vis.n_frames, dtype=float)
    starts = np.flatnonzero(np.diff(vis.segment)) + 1
    breaks = [(0.0, vis.trials[0])] + [(float(s), vis.trials[vis.segment[s]]) for s in starts]
    return x, "kept frame (the trials one after another)", breaks


def plot_visibility_bars(visibilities: Sequence, marker: str, *, path=None, title: str | None = None, dpi: int = 150):
    """Predicted Figure 3/4 bars for ``marker``: one block per layout (:class:`~camplace.visibility.Visibility`),
    one row per camera, over the frames of the trials; lost samples coloured by cause
    (:data:`CAUSE_COLOURS`)."""
    if not visibilities:
        raise ValueError("no visibility to draw")

    blocks = []
    for vis in visibilities:
        m = vis.marker_index(marker)
        blocks.append((vis.layout, vis.cameras, vis.seen[:, :, m], vis.valid[:, m], vis.first_cause()[:, :, m]))
    x, xlabel, breaks = _time_axis(visibilities[0])
    if title is None:
        title = f"Predicted camera contributions to {marker} ({', '.join(visibilities[0].trials)})"
    return plot_contribution_bars(blocks, x, xlabel=xlabel, breaks=breaks, title=title, causes=tuple(CAUSES), path=path, dpi=dpi)


def plot_observed_bars(contributions, *, path=None, title: str | None = None, dpi: int = 150):
    """Observed Figure 3 bars from a C3D camera mask (:class:`~camplace.assess.masks.Contributions`)."""
    c = contributions
    names = [f"camera {k}" for k in c.cameras]
    if title is None:
        title = f"{c.trial}: cameras that contributed to {c.marker} (C3D camera mask)"
    return plot_contribution_bars(
        [("observed", names, c.contributed, c.valid)],
        c.times,
        xlabel="time [s] from the first frame stored",
        title=title,
        path=path,
        dpi=dpi,
    )


def plot_cameras_seeing(vis, *, path=None, title: str | None = None, dpi: int = 150):
    """Markers x frames: how many cameras of the layout see each marker (dark gray: few,
    light: many; red: fewer than 2, the marker cannot be reconstructed; pale blue: not
    in the data); beside it, per marker, the % of its camera samples lost to each cause
    (:data:`CAUSE_COLOURS`)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure

    n = np.where(vis.valid, vis.n_seeing(), -1).T  # (markers, frames)
    k = vis.n_cameras
    # dark where a marker is in trouble, light where many cameras see it
    grays = [str(round(g, 3)) for g in np.linspace(0.45, 0.95, max(1, k - 1))]
    cmap = ListedColormap(["#dfe9f5", "#b2182b", "#ef8a62"] + grays[: max(0, k - 1)])
    x, xlabel, breaks = _time_axis(vis)
    step = float(np.median(np.diff(x))) if len(x) > 1 else 1.0
    fig = Figure(figsize=(12.5, 1.6 + 0.16 * vis.n_markers), layout="constrained")
    ax, side = fig.subplots(1, 2, sharey=True, width_ratios=(6.0, 1.0))
    # per marker, the lost camera samples by cause, as % of its camera samples in the data
    first = vis.first_cause()
    samples = np.maximum(vis.valid.sum(axis=0) * max(k, 1), 1)
    left = np.zeros(vis.n_markers)
    for code, cause in enumerate(CAUSES, start=1):
        share = 100.0 * (first == code).sum(axis=(0, 1)) / samples
        if share.any():
            side.barh(range(vis.n_markers), share, left=left, height=0.8, color=CAUSE_COLOURS.get(cause, "black"), label=cause)
        left += share
    side.set_xlim(0, max(5.0, float(left.max()) * 1.05) if vis.n_markers else 100.0)
    side.set_xlabel("camera samples lost [%]", fontsize=8)
    side.tick_params(labelsize=7)
    if left.any():
        side.legend(loc="lower right", fontsize=6, frameon=False)
    im = ax.imshow(
        n,
        cmap=cmap,
        vmin=-1.5,
        vmax=k + 0.5,
        aspect="auto",
        interpolation="nearest",
        extent=(x[0] - step / 2, x[-1] + step / 2, vis.n_markers - 0.5, -0.5) if len(x) else None,
    )
    ax.set_yticks(range(vis.n_markers), vis.labels, fontsize=6)
    for bx, label in breaks:
        ax.axvline(bx - step / 2, color="tab:blue", lw=1.0)
    ax.set_xlabel(xlabel)
    bar = fig.colorbar(im, ax=ax, ticks=range(-1, k + 1), pad=0.01, location="left")
    bar.ax.set_yticklabels(["not in data"] + [str(v) for v in range(k + 1)], fontsize=7)
    bar.set_label("cameras seeing the marker")
    ax.set_title(title or f"{vis.layout}: cameras seeing each marker, frame by frame (red: fewer than 2)", fontsize=10)
    if path is not None:
        _save(fig, path, dpi)
    return fig


#: Colours of the camera-count picture of a coverage solve, by count: 0, 1, 2, 3 or
#: more, and a marker not in the data.  Categorical (a count is a class here: below two a
#: marker cannot be reconstructed, at two one drop-out breaks it, three is robust), from
#: ColorBrewer's colour-blind-safe RdBu.
COUNT_COLOURS = ("#b2182b", "#f4a582", "#92c5de", "#2166ac")
COUNT_MISSING = "#f0f0f0"
COUNT_LABELS = ("0 cameras", "1 camera", "2 cameras", "3 or more")


def camera_count_classes(vis) -> np.ndarray:
    """(markers, frames) class of each marker-frame for :func:`plot_camera_count`: the
    cameras seeing it capped at 3 (0, 1, 2, 3 = three or more), -1 where the marker is not
    in the data."""
    n = np.minimum(np.asarray(vis.n_seeing()), len(COUNT_COLOURS) - 1)
    return np.where(vis.valid, n, -1).T


def plot_camera_count(vis, *, path=None, title: str | None = None, dpi: int = 150):
    """Markers x frames coloured by how many cameras of the layout see each marker, in
    four classes: 0, 1, 2, 3 or more (:data:`COUNT_COLOURS`), with a legend giving each
    class's marker-frames; light gray where the marker is not in the data.  For the
    report of a coverage solve (a :class:`~camplace.visibility.Visibility` of one layout)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    classes = camera_count_classes(vis)  # (markers, frames)
    cmap = ListedColormap([COUNT_MISSING, *COUNT_COLOURS])
    x, xlabel, breaks = _time_axis(vis)
    step = float(np.median(np.diff(x))) if len(x) > 1 else 1.0
    fig = Figure(figsize=(12.5, 1.9 + 0.16 * vis.n_markers), layout="constrained")
    ax = fig.subplots()
    ax.imshow(
        classes,
        cmap=cmap,
        vmin=-1.5,
        vmax=len(COUNT_COLOURS) - 0.5,
        aspect="auto",
        interpolation="nearest",
        extent=(x[0] - step / 2, x[-1] + step / 2, vis.n_markers - 0.5, -0.5) if len(x) else None,
    )
    ax.set_yticks(range(vis.n_markers), vis.labels, fontsize=6)
    for bx, _ in breaks:
        ax.axvline(bx - step / 2, color="black", lw=1.0)
    ax.set_xlabel(xlabel)
    total = int((classes >= 0).sum())
    handles = []
    for value, (colour, label) in enumerate(zip(COUNT_COLOURS, COUNT_LABELS)):
        count = int((classes == value).sum())
        share = 100.0 * count / total if total else 0.0
        handles.append(Patch(facecolor=colour, edgecolor="none", label=f"{label}: {count} ({share:.2f}%)"))
    handles.append(Patch(facecolor=COUNT_MISSING, edgecolor="0.6", label="marker not in the data"))
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncol=len(handles),
        fontsize=8,
        frameon=False,
        title="cameras seeing the marker (marker-frames)",
        title_fontsize=8,
    )
    ax.set_title(title or f"{vis.layout}: cameras seeing each marker, frame by frame", fontsize=10)
    if path is not None:
        _save(fig, path, dpi)
    return fig
