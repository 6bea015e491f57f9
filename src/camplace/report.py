"""Self-contained HTML reports (figures embedded as PNG), for people.

The report consumes model types and figures; it computes nothing the pipeline did not.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import io
import math
from typing import Mapping, Sequence

from .model import Lab, Layout, OcclusionMap

CSS = """
body { font-family: system-ui, -apple-system, Segoe UI, Helvetica, Arial, sans-serif; margin: 2em auto;
       max-width: 1250px; color: #222; line-height: 1.4; padding: 0 1em; }
h1 { font-size: 1.5em; margin-bottom: 0.2em; } h2 { font-size: 1.15em; margin-top: 1.8em;
       border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: left; vertical-align: top; }
th { background: #f3f3f3; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
img { max-width: 100%; border: 1px solid #ddd; } .small { color: #666; font-size: 0.85em; }
.ok { color: #176317; } .warn { color: #a15c00; } .summary { font-size: 1.05em; background: #f6f8fa;
       padding: 0.6em 1em; border-left: 4px solid #4a7bd0; }
"""


def png_bytes(fig, dpi: int = 130) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def _img(png: bytes, alt: str) -> str:
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{base64.b64encode(png).decode()}">'


def _f(x, nd=2, unit="") -> str:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return html.escape(str(x))
    if not math.isfinite(x):
        return "–"
    return f"{x:.{nd}f}{unit}"


def _table(head: Sequence[str], rows: Sequence[Sequence], numeric: Sequence[int] = ()) -> str:
    out = ["<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]
    for row in rows:
        cells = []
        for i, c in enumerate(row):
            cls = ' class="num"' if i in numeric else ""
            cells.append(f"<td{cls}>{c}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def camera_rows(layout: Layout, lab: Lab) -> list[list[str]]:
    from .optimise import installer_info

    table = (layout.solver or {}).get("cameras", {})
    rows = []
    for cam in layout.cameras:
        info = installer_info(cam, lab, layout.target)
        row = table.get(cam.name, {})
        neighbours = ", ".join(f"{html.escape(n['name'])} {_f(n['deg'], 0)}°" for n in row.get("neighbours", []))
        rows.append(
            [
                f"<b>{html.escape(cam.name)}</b>",
                "kept" if cam.kept else "new",
                html.escape(info["surface"]),
                ", ".join(_f(x) for x in cam.position),
                _f(info["height_m"]),
                _f(row.get("azimuth_deg"), 0),
                _f(info["pan_deg"], 0),
                _f(info["tilt_deg"], 0),
                _f(cam.score, 4),
                _f(cam.percentile, 0),
                neighbours,
                html.escape(info["text"]),
            ]
        )
    return rows


CAMERA_HEAD = (
    "camera", "", "surface", "position [m]", "height [m]", "azimuth [°]", "pan [°]", "tilt [°]",
    "occlusion score", "percentile", "adjacent cameras", "to install",
)


def _solver_rows(solver: Mapping) -> list[list[str]]:
    keys = [
        ("status", "status", None), ("objective", "objective (summed occlusion score)", 6),
        ("gap", "optimality gap", 6), ("time_s", "solve time [s]", 2), ("solver", "solver", None),
        ("n_candidates", "candidates", None), ("n_variables", "variables", None),
        ("n_constraints", "constraints", None), ("n_solves", "MILP solves", None),
        ("separation", "separation measure", None), ("min_separation_deg", "minimum separation [°]", 1),
        ("min_separation_found", "smallest separation in the layout [°]", 1), ("statistic", "cost statistic", None),
        ("spacing", "candidate spacing [m]", 3),
    ]
    rows = []
    for key, label, nd in keys:
        if key in solver:
            v = solver[key]
            rows.append([html.escape(label), _f(v, nd) if nd is not None else html.escape(str(v))])
    return rows


def solve_report(
    omap: OcclusionMap,
    lab: Lab,
    layout: Layout,
    *,
    figures: Mapping[str, bytes],
    inputs: Mapping[str, str],
    title: str = "camplace: recommended camera layout",
) -> str:
    """HTML text of the ``camplace solve`` report."""
    solver = dict(layout.solver or {})
    n_new = sum(not c.kept for c in layout.cameras)
    n_kept = len(layout.cameras) - n_new
    status = str(solver.get("status", ""))
    ok = "optimal" in status
    summary = (
        f"{len(layout.cameras)} cameras ({n_new} placed, {n_kept} kept); solver status "
        f'<span class="{"ok" if ok else "warn"}">{html.escape(status)}</span>, objective '
        f"{_f(solver.get('objective'), 4)}, gap {_f(solver.get('gap'), 4)}, "
        f"{_f(solver.get('time_s'), 2)} s; smallest separation {_f(solver.get('min_separation_found'), 0)}° "
        f"(minimum {_f(solver.get('min_separation_deg'), 0)}°, {html.escape(str(solver.get('separation', '')))})."
    )
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f"<p class='small'>{html.escape(lab.name or lab.source or 'lab')} · written "
        f"{_dt.datetime.now().strftime('%Y-%m-%d %H:%M')} by camplace</p>",
        f"<p class='summary'>{summary}</p>",
        "<h2>Occlusion map and cameras</h2>",
        "<p>Gray levels: how often a camera at that place would see one marker hidden behind, or "
        "merged with, another (black = most often, white = never).  Open circles: recommended "
        "cameras; solid circles: kept cameras; dots: where cameras may be mounted.</p>",
    ]
    if "map" in figures:
        parts.append(_img(figures["map"], "occlusion map with cameras"))
    if "plan" in figures:
        parts += ["<h2>Plan view</h2>", _img(figures["plan"], "plan view of the cameras")]
    parts += ["<h2>Cameras</h2>", _table(CAMERA_HEAD, camera_rows(layout, lab), numeric=(4, 5, 6, 7, 8, 9))]
    parts.append(
        "<p class='small'>Score: the occlusion statistic over the map patch around the camera "
        "(lower is better); percentile: its rank among all candidates (0 = cleanest). Pan is "
        "measured counter-clockwise from the first horizontal axis; tilt is negative looking "
        "down. Adjacent cameras and their angles are measured at the target point.</p>"
    )
    parts += ["<h2>Solver</h2>", _table(("", ""), _solver_rows(solver))]
    for n in solver.get("notes", []):
        parts.append(f"<p class='warn'>{html.escape(str(n))}</p>")
    alts = solver.get("alternatives") or []
    if alts:
        rows = [
            [
                str(i + 1), _f(a["cost"], 4), f"+{100 * a['relative']:.2f}%" if math.isfinite(a["relative"]) else "–",
                html.escape(", ".join(a.get("moved", [])) or "–"),
                html.escape("; ".join(f"{c.name} ({', '.join(_f(x) for x in c.position)})" for c in a["cameras"])),
            ]
            for i, a in enumerate(alts)
        ]
        parts += [
            "<h2>Alternatives</h2>",
            "<p>The next best distinct layouts (each moves at least one camera further than "
            f"{_f(solver.get('alternative_radius', float('nan')))} m). Cameras that stay put in all of them: "
            f"<b>{html.escape(', '.join(solver.get('stable', [])) or 'none')}</b>.</p>",
            _table(("#", "cost", "vs optimum", "moved", "cameras"), rows, numeric=(1, 2)),
        ]
    trials = [[html.escape(t[0]), html.escape(t[1]), str(t[2]), _f(t[3], 3)] for t in omap.trials]
    parts += [
        "<h2>Inputs</h2>",
        _table(("trial", "file", "frames", "weight"), trials, numeric=(2, 3)),
        _table(("", ""), [[html.escape(k), html.escape(str(v))] for k, v in inputs.items()]),
        "<p class='small'>Method: the ray projection method (Manal &amp; Gardinier, 2006) and a "
        "MILP over candidate positions; see docs/method.md.</p>",
        "</body></html>",
    ]
    return "\n".join(parts)


# ----------------------------------------------------------------------------- compare


def _pct(x) -> str:
    return _f(x, 1, "%")


def compare_report(
    comparison,
    *,
    figures: Mapping[str, bytes],
    inputs: Mapping[str, str],
    title: str = "camplace: camera layouts compared",
) -> str:
    """HTML text of the ``camplace compare`` report (:class:`~camplace.comparison.Comparison`).

    ``figures``: ``plan``, ``bars``, and per layout ``map:NAME`` and ``seeing:NAME``
    (PNG bytes); missing ones are left out.
    """
    c = comparison
    lab = c.lab
    head = c.headline()
    summary = c.summary()
    best = min(head, key=lambda r: (r["marker_frames_below_2"], r["transitions"]))
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f"<p class='small'>{html.escape(lab.name or lab.source or 'lab')} · trials {html.escape(', '.join(c.trials))} · "
        f"written {_dt.datetime.now().strftime('%Y-%m-%d %H:%M')} by camplace</p>",
        f"<p class='summary'>{len(head)} layouts over {summary['frames']} frames. Fewest marker-frames that fewer than "
        f"two cameras see: <b>{html.escape(best['layout'])}</b> ({best['marker_frames_below_2']}, "
        f"{best['transitions']} camera drop-in/out transitions).</p>",
    ]
    for n in c.notes:
        parts.append(f"<p class='warn'>{html.escape(n)}</p>")
    rows = [
        [
            f"<b>{html.escape(r['layout'])}</b>",
            str(r["cameras"]),
            _f(r["occlusion_score"], 4),
            _f(r["min_separation_deg"], 0) + "°" + (f" <span class='warn'>({r['separation_violations']} too close)</span>" if r["separation_violations"] else ""),
            _pct(r["frames_losing_a_marker_pct_mean"]),
            _pct(r["frames_losing_a_marker_pct_max"]),
            str(r["marker_frames_below_2"]),
            str(r["frames_with_a_marker_below_2"]),
            str(r["transitions"]),
            str(r["longest_unreconstructed"]),
            f"{r['marker_frames_below_2_chosen']} / {r['marker_transitions_chosen']}",
        ]
        for r in head
    ]
    parts += [
        "<h2>Side by side</h2>",
        _table(
            (
                "layout", "cameras", "occlusion score", "smallest separation", "frames losing ≥1 marker (mean per camera)",
                "(worst camera)", "marker-frames seen by < 2 cameras", "frames with a marker < 2", "drop-in/out transitions",
                "longest stretch < 2 [frames]", f"{c.marker}: frames < 2 / transitions",
            ),
            rows,
            numeric=tuple(range(1, 11)),
        ),
        "<p class='small'>Occlusion score: the summed map cost of the layout's cameras (lower is better). "
        "A camera <i>loses</i> a marker in a frame when, seen from its position, the marker's disc "
        f"overlaps another's (merged: {'both lost' if c.visibility[0].lost_rule == 'both' else 'the farther one lost'}) "
        "or lies entirely behind a nearer one (hidden: the far "
        f"one lost){' or is outside its field of view' if c.visibility[0].fov_deg else ''}; merge margin "
        f"{_f(c.visibility[0].merge_margin_deg, 3)}°. A marker seen by fewer than 2 cameras cannot be "
        "reconstructed; each camera dropping in or out is a transition, where trajectories can jump "
        "(the paper's Figure 3). See docs/compare.md.</p>",
    ]
    if "bars" in figures:
        parts += [
            f"<h2>{html.escape(c.marker)}: which camera sees it, frame by frame</h2>",
            "<p>The paper's Figures 3 and 4, predicted: per camera, gray where it sees the marker, black where it "
            "loses it, white where the marker is not in the data; above, how many cameras see it.</p>",
            _img(figures["bars"], f"camera contributions to {c.marker}"),
        ]
    if "plan" in figures:
        parts += ["<h2>Plan view</h2>", _img(figures["plan"], "plan view of the layouts")]
    for layout, vis, lay in zip(c.layouts, c.visibility, summary["layouts"]):
        name = layout.name
        parts.append(f"<h2>Layout {html.escape(name)}</h2>")
        if lay["source"]:
            parts.append(f"<p class='small'>from {html.escape(lay['source'])}</p>")
        if f"map:{name}" in figures:
            parts.append(_img(figures[f"map:{name}"], f"occlusion map with the cameras of {name}"))
        loss = vis.camera_loss_percent()
        tr = vis.transitions().sum(axis=1)
        reasons = vis.reasons()
        table = (layout.solver or {}).get("cameras", {})
        cam_rows = []
        for k, cam in enumerate(layout.cameras):
            nb = ", ".join(f"{html.escape(n['name'])} {_f(n['deg'], 0)}°" for n in table.get(cam.name, {}).get("neighbours", []))
            cam_rows.append(
                [
                    f"<b>{html.escape(cam.name)}</b>", "kept" if cam.kept else "", html.escape(cam.surface or ""),
                    ", ".join(_f(x) for x in cam.position), _f(cam.score, 4), _f(cam.percentile, 0), nb,
                    _pct(loss[k]), str(int(reasons["merged"][k])), str(int(reasons["hidden"][k])),
                    str(int(reasons["outside"][k])), str(int(tr[k])),
                ]
            )
        parts.append(
            _table(
                (
                    "camera", "", "surface", "position [m]", "occlusion score", "percentile", "adjacent cameras",
                    "frames losing ≥1 marker", "merged samples", "hidden samples", "outside view", "transitions",
                ),
                cam_rows,
                numeric=(4, 5, 7, 8, 9, 10, 11),
            )
        )
        for v in (layout.solver or {}).get("violations", []):
            parts.append(
                f"<p class='warn'>{html.escape(v['cameras'][0])} and {html.escape(v['cameras'][1])} are "
                f"{_f(v['deg'], 0)}° apart, below the minimum separation.</p>"
            )
        if f"seeing:{name}" in figures:
            parts.append(_img(figures[f"seeing:{name}"], f"cameras seeing each marker, {name}"))
        mloss = vis.marker_loss_percent()
        gap = vis.longest_gap()
        m_rows = []
        for m, row in enumerate(lay["markers"]):
            cs = row["cameras_seeing"]
            m_rows.append(
                [html.escape(row["label"]), str(row["frames"])]
                + [_f(mloss[k, m], 0) for k in range(vis.n_cameras)]
                + [
                    f"{cs['min'] if cs['min'] is not None else '–'} / {_f(cs['mean'], 1)}",
                    str(row["frames_below_2"]), str(row["transitions"]), str(row["count_changes"]),
                    str(int(gap[:, m].max())) if vis.n_cameras else "0", str(row["longest_unreconstructed"]),
                ]
            )
        parts += [
            "<details><summary>Per marker: % of its frames lost by each camera, cameras seeing it, "
            "transitions, gaps</summary>",
            _table(
                ["marker", "frames"] + [f"{cam} lost [%]" for cam in vis.cameras]
                + ["cameras seeing (min / mean)", "frames < 2", "transitions", "camera-count changes",
                   "longest loss, one camera [frames]", "longest stretch < 2 [frames]"],
                m_rows,
                numeric=tuple(range(1, 2 + vis.n_cameras + 6)),
            ),
            "</details>",
        ]
    parts += [
        "<h2>Inputs</h2>",
        _table(("", ""), [[html.escape(k), html.escape(str(v))] for k, v in inputs.items()]),
        "<p class='small'>Method: the ray projection method (Manal &amp; Gardinier, 2006) for the map; "
        "an exact pinhole test from each camera position for the drop-out; see docs/compare.md.</p>",
        "</body></html>",
    ]
    return "\n".join(parts)
