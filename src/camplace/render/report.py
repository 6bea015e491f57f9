"""Self-contained HTML reports (figures embedded as PNG), for people.

The report consumes model types and figures; it computes nothing the pipeline did not.
The pages are Jinja2 templates shipped with the package (``camplace/render/templates``),
rendered with autoescaping: every name that comes from a file (lab, layout, trial,
camera, marker) is HTML-escaped, so a name such as ``<script>`` shows as text.  This is
the only module that imports jinja2, and only when a report is written.
"""

from __future__ import annotations

import base64
import datetime as _dt
import functools
import io
import math
from collections.abc import Mapping, Sequence

from camplace.assess.explain import CAUSE_WORDS
from camplace.model import Lab, Layout, OcclusionMap
from camplace.optimise import installer_info
from camplace.visibility.predict import camera_model_text


def png_bytes(fig, dpi: int = 130) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


# ----------------------------------------------------------------------------- filters


def _deg(x) -> str:
    """An angle in whole degrees (``52°``); ``n/a`` where there is none (one camera has no
    pair to be separated from)."""
    text = _num(x, 0, "°")
    return "n/a" if text == "–" else text


def _num(x, nd: int = 2, unit: str = "") -> str:
    """A number with ``nd`` decimals (and ``unit``); '–' when not finite; anything that is
    not a number as its text (escaped by the template)."""
    try:
        x = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(x):
        return "–"
    return f"{x:.{nd}f}{unit}"


def _pct(x) -> str:
    return _num(x, 1, "%")


def _position(p) -> str:
    """A point [m] as 'x, y, z' with 2 decimals."""
    return ", ".join(_num(x) for x in p)


def _increase(relative) -> str:
    """A relative cost above the optimum as '+1.23%' ('–' when the optimum is 0)."""
    return f"+{100 * relative:.2f}%" if math.isfinite(relative) else "–"


def _png_data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


@functools.lru_cache(maxsize=1)
def _environment():
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.PackageLoader("camplace.render", "templates"),
        autoescape=True,
        # a name the template expects but the caller did not give is a bug: fail loudly
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters.update(num=_num, deg=_deg, pct=_pct, position=_position, increase=_increase, png_data_uri=_png_data_uri)
    env.globals["nan"] = float("nan")
    return env


def _render(template: str, **context) -> str:
    return _environment().get_template(template).render(**context)


def _written() -> str:
    return _dt.datetime.now().strftime("%Y-%m-%d %H:%M")


# ----------------------------------------------------------------------------- solve


def _camera_rows(layout: Layout, lab: Lab) -> list[dict]:
    """Per camera: the Camera, its installer information and its separation-table row."""
    table = layout.info.cameras if layout.info is not None else {}
    return [
        {
            "camera": cam,
            "install": installer_info(cam, lab, layout.target),
            "angles": table.get(cam.name),
            "model": camera_model_text(cam, lab),
        }
        for cam in layout.cameras
    ]


def _loss_rows(layout: Layout, losses: Mapping | None, top: int):
    """Per camera: its markers lost most, with the main cause and the worst occluder;
    None when the report has no trials to test against."""
    if not losses:
        return None

    rows = []
    for cam in layout.cameras:
        e = losses.get(cam.name)
        if e is None:
            continue
        markers = [
            {
                "label": m.label,
                "lost_pct": m.lost_pct,
                "cause": CAUSE_WORDS.get(m.main_cause, m.main_cause),
                "causes": ", ".join(f"{c} {m.cause_pct(c):.0f}%" for c in m.causes if m.causes[c]),
                "occluder": m.occluders[0][0] if m.occluders else "",
            }
            for m in e.worst(top)
        ]
        share = 100.0 * e.lost / e.samples if e.samples else float("nan")
        rows.append({"camera": cam.name, "lost_pct": share, "markers": markers})
    return rows


def solve_report(
    omap: OcclusionMap,
    lab: Lab,
    layout: Layout,
    *,
    figures: Mapping[str, bytes],
    inputs: Mapping[str, str],
    title: str = "camplace: recommended camera layout",
    losses: Mapping | None = None,
    top: int = 5,
    calibration: Mapping | None = None,
    agreement: Mapping | None = None,
    coverage: Sequence[Mapping] = (),
) -> str:
    """HTML text of the ``camplace solve`` report.

    ``coverage``: for a coverage solve, one mapping per layout shown (the recommended,
    and the lab's current cameras): ``name``, ``figures`` (the exact coverage figures of
    :func:`camplace.optimise.coverage.layout_coverage`) and ``figure`` (PNG bytes of the
    cameras seeing each marker, or None).

    ``losses``: camera name -> :class:`~camplace.assess.explain.Explanation` (the markers it
    loses, by cause); the report lists each camera's ``top`` markers lost most.
    ``calibration``: the calibration file the cameras came from (``source``, ``vendor``,
    ``convention``, ``notes``, per camera ``residual_mm`` and ``fov_deg``), shown in a
    section of its own; ``agreement``: a
    :meth:`~camplace.assess.masks.MaskAgreement.summary` (predicted against observed
    drop-out, per camera).

    ``figures``: ``map`` and ``plan`` (PNG bytes); missing ones are left out.
    ``inputs``: what the run was given (shown as a table).
    """
    n_new = sum(not c.kept for c in layout.cameras)
    return _render(
        "solve.html.j2",
        title=title,
        lab_label=lab.name or lab.source or "lab",
        written=_written(),
        solver=layout.info,
        solver_table=layout.info.to_dict() if layout.info is not None else {},
        status=str(getattr(layout.info, "status", "")),
        cameras=_camera_rows(layout, lab),
        has_models=lab.camera.is_set or any(c.has_model for c in layout.cameras),
        n_new=n_new,
        n_kept=len(layout.cameras) - n_new,
        figures=figures,
        losses=_loss_rows(layout, losses, top),
        layers=omap.layers,
        notes=omap.notes,
        trials=omap.trials,
        inputs=inputs,
        calibration=None if calibration is None else _none_as_nan(calibration),
        agreement=None if agreement is None else _none_as_nan(agreement),
        coverage=list(coverage),
        jumps=_jump_rows(getattr(layout.info, "jumps", None)),
    )


def _jump_rows(jumps, top: int = 15) -> dict | None:
    """The report's trajectory-jump section: the totals and the ``top`` markers with the
    most jumps above the threshold (then the largest), from a
    :class:`~camplace.model.JumpFigures` (None: no section)."""
    if jumps is None:
        return None
    out = _none_as_nan(jumps.to_dict(markers=False))
    moved = [m for m in jumps.markers if m.transitions]
    moved.sort(key=lambda m: (-m.above, -(m.max_mm or 0.0), m.label))
    out["markers"] = [_none_as_nan(m.to_dict()) for m in moved[:top]]
    out["n_markers"] = len(moved)
    out["above"] = [(mm, n) for mm, n in jumps.above]
    out["above_heads"] = [f"marker-frames above {mm:g} mm" for mm, _ in jumps.above]
    return out


def _none_as_nan(value):
    """JSON-ready summaries say None for "not defined"; the number filter shows NaN as '–'."""
    if isinstance(value, Mapping):
        return {k: _none_as_nan(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_none_as_nan(v) for v in value]
    return float("nan") if value is None else value


# ----------------------------------------------------------------------------- compare


def _layout_section(layout: Layout, vis, lay: Mapping, lab: Lab | None = None) -> dict:
    """What the report shows of one layout of a comparison: its cameras with their
    drop-out figures, its separation violations and the per-marker table."""
    loss = vis.camera_loss_percent()
    transitions = vis.transitions().sum(axis=1)
    reasons = vis.reasons()
    pct = vis.loss_by_cause_percent()

    table = layout.info.cameras if layout.info is not None else {}
    cameras = [
        {
            "camera": cam,
            "model": camera_model_text(cam, lab),
            "view": vis.views[k] if vis.views else "",
            "neighbours": table[cam.name].neighbours if cam.name in table else (),
            "loss": loss[k],
            **{name: int(reasons[name][k]) for name in reasons},
            "pct": {name: pct[name][k] for name in pct},
            "transitions": int(transitions[k]),
        }
        for k, cam in enumerate(layout.cameras)
    ]
    marker_loss = vis.marker_loss_percent()
    gap = vis.longest_gap()
    markers = [
        {
            "label": row["label"],
            "frames": row["frames"],
            "lost": [marker_loss[k, m] for k in range(vis.n_cameras)],
            "seeing_min": row["cameras_seeing"]["min"],
            "seeing_mean": row["cameras_seeing"]["mean"],
            "frames_below_2": row["frames_below_2"],
            "frames_below_3": row["frames_below_3"],
            "below_2_by_cause": row["frames_below_2_by_cause"],
            "transitions": row["transitions"],
            "count_changes": row["count_changes"],
            "longest_loss": int(gap[:, m].max()) if vis.n_cameras else 0,
            "longest_unreconstructed": row["longest_unreconstructed"],
        }
        for m, row in enumerate(lay["markers"])
    ]
    return {
        "layout": layout,
        "source": lay["source"],
        "cameras": cameras,
        "violations": list(layout.info.violations) if layout.info is not None else [],
        "camera_names": list(vis.cameras),
        "markers": markers,
    }


#: The per-camera table's column heading of each cause of loss.
_CAUSE_HEADS = {
    "merged": "samples lost: merged",
    "hidden": "hidden by a marker",
    "body": "body",
    "obstacle": "obstacle",
    "outside": "outside view",
    "facing": "behind its own segment",
}


def _body_words(comparison) -> str:
    """One line on the body segments the comparison tested, trial by trial."""
    words = []
    for trial, b in zip(comparison.trials, comparison.body):
        if b is None:
            words.append(f"{trial}: none")
            continue
        text = f"{trial}: {len(b['segments'])} segments" + (f" (template {b['template']})" if b["template"] else "")
        if b["not_formed"]:
            text += "; not formed: " + ", ".join(f"{n} ({why})" for n, why in b["not_formed"])
        words.append(text)
    return "; ".join(words) if words else "none"


def compare_report(
    comparison,
    *,
    figures: Mapping[str, bytes],
    inputs: Mapping[str, str],
    title: str = "camplace: camera layouts compared",
) -> str:
    """HTML text of the ``camplace compare`` report (:class:`~camplace.assess.compare.Comparison`).

    ``figures``: ``plan``, ``bars``, and per layout ``map:NAME`` and ``seeing:NAME``
    (PNG bytes); missing ones are left out.
    """
    c = comparison
    head = c.headline()
    summary = c.summary()
    vis0 = c.visibility[0]
    return _render(
        "compare.html.j2",
        title=title,
        lab_label=c.lab.name or c.lab.source or "lab",
        trials=c.trials,
        written=_written(),
        headline=head,
        frames=summary["frames"],
        best=min(head, key=lambda r: (r["marker_frames_below_2"], r["transitions"])),
        marker_frames=int(vis0.valid.sum()),
        causes=list(summary["causes"]),
        cause_heads=tuple(_CAUSE_HEADS.get(k, k) for k in summary["causes"]),
        facing_deg=c.lab.body.facing_deg,
        body=_body_words(c),
        obstacles=[o.name for o in c.lab.obstacles],
        notes=c.notes,
        marker=c.marker,
        lost_rule=vis0.lost_rule,
        fov_deg=vis0.fov_deg,
        merge_margin_deg=vis0.merge_margin_deg,
        figures=figures,
        layouts=[_layout_section(lay, vis, s, c.lab) for lay, vis, s in zip(c.layouts, c.visibility, summary["layouts"])],
        limited_view=vis0.fov_deg is not None or any(v != "unlimited" for vis in c.visibility for v in vis.views),
        inputs=inputs,
        by_trial=summary.get("by_trial", []),
        held_out=any(r["role"] == "solved on" for r in summary.get("by_trial", [])),
        triangulation=summary.get("triangulation", []),
        failures=summary.get("failures", []),
    )
