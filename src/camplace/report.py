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
