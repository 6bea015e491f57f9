"""The Dash app of ``camplace view``: the scene, the controls and the panel.

One user on 127.0.0.1: the :class:`~camplace.app.session.ViewSession` lives in the
server process, and every callback edits it under one lock.  Updates after a move patch
the figure (:class:`dash.Patch`): only the cameras, frusta and marker colours travel,
not the room.  Everything the page loads comes from the installed ``dash`` and
``plotly`` packages (``serve_locally``): nothing is fetched from the internet.
"""

from __future__ import annotations

import json
import threading
import time

import numpy as np

from camplace.app import requests, scene
from camplace.app._extra import require
from camplace.app.session import ViewSession, panel_figures
from camplace.errors import CamplaceError
from camplace.model import LAYERS

#: Arrow keys press the nudge buttons (not while typing in a field).
KEYS_JS = """
document.addEventListener('keydown', function (e) {
  var t = e.target && e.target.tagName;
  if (t === 'INPUT' || t === 'TEXTAREA' || t === 'SELECT') { return; }
  var id = {ArrowLeft: 'nudge-left', ArrowRight: 'nudge-right', ArrowUp: 'nudge-up', ArrowDown: 'nudge-down'}[e.key];
  if (!id) { return; }
  var b = document.getElementById(id);
  if (b) { e.preventDefault(); b.click(); }
});
"""

#: Where the viewer starts: above a corner of the room, looking across it.
EYE = {"x": -0.95, "y": -1.05, "z": 0.75}

#: Most cameras "solve from here" adds in one press.
MAX_EXTRA = 100

CAUSE_COLOURS = {
    "merged": "#000000",
    "hidden": "#8c510a",
    "body": "#d95f02",
    "obstacle": "#7570b3",
    "outside": "#74add1",
    "facing": "#1b9e77",
}


class Frames:
    """The subject frame by frame: every trial's frames one after another, markers in the
    visibility's label order, with each trial's body segments."""

    def __init__(self, session: ViewSession, labels):
        fig = session.figures
        self.labels = tuple(labels)
        index = {l: k for k, l in enumerate(self.labels)}
        parts, self.where = [], []
        for t, trial in enumerate(fig.trials):
            p = np.full((trial.n_frames, len(self.labels), 3), np.nan)
            p[:, [index[l] for l in trial.labels]] = trial.positions
            parts.append(p)
            self.where += [(t, f) for f in range(trial.n_frames)]
        self.points = np.concatenate(parts) if parts else np.zeros((0, len(self.labels), 3))
        self.segments = fig.segments
        self.names = [t.name for t in fig.trials]
        self.rates = [t.rate for t in fig.trials]

    def __len__(self) -> int:
        return len(self.points)

    def at(self, i: int):
        i = int(np.clip(i, 0, max(0, len(self) - 1)))
        t, f = self.where[i]
        seg = self.segments[t]
        ends = (None, None) if seg is None or seg.n_segments == 0 else (seg.start[f], seg.end[f])
        return self.points[i], ends, f"{self.names[t]} frame {f + 1} ({f / self.rates[t]:.2f} s)"


def _fmt(x, nd=1, unit=""):
    return "-" if x is None else f"{x:.{nd}f}{unit}"


def build_app(session: ViewSession, *, scale: str = "linear", title: str = "camplace view"):
    """The Dash app for ``session`` (call ``app.run`` or serve ``app.server``)."""
    require()
    import flask
    from dash import Dash, Input, Output, Patch, State, ctx, dcc, html, no_update
    from dash.exceptions import PreventUpdate

    lock = threading.Lock()
    lab, omap = session.lab, session.figures.omap
    mountable = session.figures.candidates.surface_names
    surface_names = list(omap.surfaces)
    layers = ["total"] + [k for k in LAYERS if k in omap.held_layers]

    state: dict = {}

    def recompute() -> dict:
        t0 = time.perf_counter()
        comp = session.comparison(state.get("marker"))
        figs = panel_figures(comp)
        state["vis"] = comp.visibility[0]
        state["seeing"] = state["vis"].n_seeing()
        state["marker"] = comp.marker
        figs["elapsed_ms"] = 1000.0 * (time.perf_counter() - t0)
        state["figs"] = figs
        return figs

    recompute()
    frames = Frames(session, state["vis"].labels)
    static = scene.static_traces(lab, omap, None, scale, mountable)
    obstacles = [scene.obstacle_mesh(o) for o in lab.obstacles]
    n_static = len(static) + len(obstacles)
    index = {name: n_static + k for k, name in enumerate(scene.TRACES[3:])}  # target, frusta, cameras, segments, markers
    hidden = scene.hidden_walls(EYE, lab, surface_names)
    for k, name in enumerate(surface_names):
        static[k]["visible"] = name not in hidden

    def camera_part():
        cams = session.current.cameras
        return scene.camera_traces(cams, [session.aim_of(c) for c in cams], session.selected, lab.up, session.fov_deg)

    def subject_part(i: int):
        pts, (a, b), label = frames.at(i)
        seeing = state["seeing"][int(np.clip(i, 0, len(frames) - 1))] if len(frames) else np.zeros(0)
        return scene.subject_traces(pts, frames.labels, seeing, a, b), label

    tgt = session.figures.target
    target = {
        "type": "scatter3d",
        "mode": "markers",
        "name": "target",
        "x": [tgt[0]],
        "y": [tgt[1]],
        "z": [tgt[2]],
        "marker": {"size": 4, "color": "#ff7f0e", "symbol": "cross"},
        "hovertemplate": "target<extra></extra>",
    }
    frusta, cams = camera_part()
    (segs, marks), frame_label = subject_part(0)
    figure = {"data": static + obstacles + [target, frusta, cams, segs, marks], "layout": scene.scene_layout(lab, EYE)}

    # ------------------------------------------------------------------ the panel

    def panel(figs: dict):
        t, lay = figs["table"], figs["layout"]
        causes = figs["causes"]
        sep, min_sep = t["min_separation_deg"], lay["cameras"] and session.figures.min_separation_deg
        too_close = sep is not None and sep < session.figures.min_separation_deg
        head = [html.Th(h) for h in ["camera", "surface", "x, y, z [m]", "score", "pct", "frames losing a marker [%]"]]
        head += [html.Th(f"{c} [%]") for c in causes]
        rows = []
        for c in lay["cameras"]:
            sel = c["name"] == session.selected
            cells = [
                html.Td(c["name"]),
                html.Td(c["surface"] or "-"),
                html.Td(", ".join(f"{x:.2f}" for x in c["position"])),
                html.Td(_fmt(c["score"], 4), className="num"),
                html.Td(_fmt(c["percentile"], 0), className="num"),
                html.Td(_fmt(c["frames_losing_a_marker_pct"]), className="num drop"),
            ] + [html.Td(_fmt(c["lost_samples_pct"][k], 2), className="num") for k in causes]
            rows.append(html.Tr(cells, className="selected" if sel else "", **{"data-camera": c["name"]}))
        below = t["marker_frames_below_2_by_cause"]
        return [
            html.Div(
                [
                    html.Span("summed occlusion score "),
                    html.B(_fmt(t["occlusion_score"], 4), id="total-score"),
                    html.Span(" · smallest separation "),
                    html.B(_fmt(sep, 1, "°"), id="min-sep", style={"color": "#d62728" if too_close else "inherit"}),
                    html.Span(
                        f" (minimum {min_sep or session.figures.min_separation_deg:.0f}°, {t['separation_violations']} pair(s) closer)"
                    ),
                ]
            ),
            html.Div(
                [
                    html.Span("marker-frames seen by fewer than 2 cameras "),
                    html.B(str(t["marker_frames_below_2"]), id="below-2"),
                    html.Span(", fewer than 3 "),
                    html.B(str(t["marker_frames_below_3"]), id="below-3"),
                    html.Span(
                        " (below 2, by cause: " + ", ".join(f"{k} {v}" for k, v in below.items() if v) + ")" if any(below.values()) else ""
                    ),
                ]
            ),
            html.Table([html.Thead(html.Tr(head)), html.Tbody(rows)], id="camera-table"),
            html.Div(f"updated in {figs['elapsed_ms']:.0f} ms", id="elapsed", className="quiet"),
            html.Pre(json.dumps({k: figs[k] for k in ("table", "layout", "marker")}), id="panel-data", hidden=True),
        ]

    def bars(marker: str) -> dict:
        vis = state["vis"]
        m = vis.marker_index(marker)
        code = np.where(vis.valid[None, :, m], np.where(vis.seen[:, :, m], 1, 1 + vis.first_cause()[:, :, m]), 0)
        names = list(CAUSE_COLOURS)
        colours = ["#ffffff", "#9e9e9e"] + [CAUSE_COLOURS[c] for c in names]
        n = len(colours)
        cs = []
        for k, c in enumerate(colours):
            cs += [[k / n, c], [(k + 1) / n, c]]
        x = np.arange(vis.n_frames)
        seeing = np.where(vis.valid[:, m], vis.seen[:, :, m].sum(axis=0), np.nan)
        return {
            "data": [
                {
                    "type": "scatter",
                    "x": x,
                    "y": seeing,
                    "mode": "lines",
                    "line": {"shape": "hvh", "color": "#1f77b4"},
                    "name": "cameras seeing it",
                    "yaxis": "y2",
                },
                {
                    "type": "heatmap",
                    "x": x,
                    "y": list(vis.cameras),
                    "z": code,
                    "zmin": -0.5,
                    "zmax": n - 0.5,
                    "colorscale": cs,
                    "showscale": False,
                    "name": "",
                    "hovertemplate": "%{y} frame %{x}<extra></extra>",
                },
            ],
            "layout": {
                "margin": {"l": 60, "r": 10, "t": 30, "b": 30},
                "height": 120 + 18 * vis.n_cameras,
                "title": {
                    "text": f"{vis.labels[m]}: gray seen, black merged, brown hidden, orange body, purple obstacle, "
                    "blue outside, white not in the data",
                    "font": {"size": 11},
                },
                "yaxis": {"domain": [0, 0.7], "autorange": "reversed"},
                "yaxis2": {"domain": [0.75, 1], "title": {"text": "seeing"}},
                "xaxis": {"title": {"text": "frame (the trials one after another)"}},
                "showlegend": False,
            },
        }

    def camera_options():
        return [{"label": f"{c.name}{' (kept)' if c.kept else ''}", "value": c.name} for c in session.current.cameras]

    # ------------------------------------------------------------------ the page

    app = Dash(__name__, title=title, serve_locally=True, update_title=None, assets_folder="__no_assets__")
    app.index_string = app.index_string.replace("{%renderer%}", "{%renderer%}<script>" + KEYS_JS + "</script>")
    button = {"margin": "2px"}
    app.layout = html.Div(
        [
            html.Div(
                [
                    dcc.Graph(id="scene", figure=figure, style={"height": "72vh"}, config={"displaylogo": False, "scrollZoom": True}),
                    html.Div(
                        [
                            html.Button("▶ play", id="play", style=button),
                            html.Span(frame_label, id="frame-label", style={"margin": "0 8px"}),
                            dcc.Slider(
                                id="frame",
                                min=0,
                                max=max(0, len(frames) - 1),
                                step=1,
                                value=0,
                                marks=None,
                                tooltip={"placement": "bottom"},
                                updatemode="drag",
                            ),
                            dcc.Interval(id="tick", interval=100, disabled=True),
                            # bumped by an edit: the scene is patched by its own callback, after the panel
                            # is shown, so the figures never wait for the 3-D redraw
                            dcc.Store(id="moved", data=0),
                        ]
                    ),
                ],
                style={"flex": "3", "minWidth": "0"},
            ),
            html.Div(
                [
                    html.H3("camplace view", style={"margin": "4px 0"}),
                    html.Div(f"{lab.source or 'default lab'} · {len(frames)} frames of {', '.join(frames.names)}", className="quiet"),
                    dcc.Dropdown(
                        id="layout-choice",
                        options=[{"label": l.name or s, "value": i} for i, (l, s) in enumerate(zip(session.layouts, session.sources))],
                        value=session.chosen,
                        clearable=False,
                        style={"display": "block" if len(session.layouts) > 1 else "none"},
                    ),
                    html.Div("camera to move (then click a mountable band, or use the arrow keys):"),
                    dcc.RadioItems(id="camera", options=camera_options(), value=session.selected, inline=True),
                    html.Div(
                        [
                            html.Button("←", id="nudge-left", style=button),
                            html.Button("↑", id="nudge-up", style=button),
                            html.Button("↓", id="nudge-down", style=button),
                            html.Button("→", id="nudge-right", style=button),
                            html.Button("undo", id="undo", style=button),
                            html.Button("reset", id="reset", style=button),
                        ]
                    ),
                    html.Div(
                        [
                            dcc.Input(id="save-path", value="layout-view.yaml", type="text", style={"width": "14em"}),
                            html.Button("save layout", id="save", style=button),
                        ]
                    ),
                    html.Div(
                        [
                            html.Span("solve from here, adding "),
                            dcc.Input(id="extra", value=1, type="number", min=0, step=1, style={"width": "4em"}),
                            html.Span(" camera(s) "),
                            html.Button("solve from here", id="solve", style=button),
                        ]
                    ),
                    html.Div([html.Span("map layer "), dcc.RadioItems(id="layer", options=layers, value="total", inline=True)]),
                    dcc.Loading(html.Div(session.message or "ready", id="status", className="status")),
                    html.Div(panel(state["figs"]), id="panel"),
                    html.Div(
                        [
                            html.Span("bar chart (the paper's Fig. 3/4) for marker "),
                            dcc.Dropdown(id="marker", options=list(state["vis"].labels), value=state["marker"], clearable=False),
                        ]
                    ),
                    dcc.Graph(id="bars", figure=bars(state["marker"]), config={"displaylogo": False}),
                ],
                style={"flex": "2", "minWidth": "0", "padding": "0 8px", "fontFamily": "sans-serif", "fontSize": "13px"},
            ),
        ],
        style={"display": "flex"},
    )

    # ------------------------------------------------------------------ requests

    # Every POST to a callback is checked before Dash reads it: a malformed one is a 400
    # with a short reason, never a traceback in the log (app.requests).
    server = app.server
    server.config["MAX_CONTENT_LENGTH"] = requests.MAX_BODY
    update_route = app.config.routes_pathname_prefix + "_dash-update-component"
    shapes: dict = {}

    @server.before_request
    def check_request():
        if flask.request.path != update_route or flask.request.method != "POST":
            return None
        if not shapes:
            shapes.update(requests.callback_shapes(app.callback_map))
        if flask.request.mimetype != "application/json" or flask.request.headers.get("Content-Encoding", "identity") != "identity":
            return _bad("expected an uncompressed application/json body")
        try:
            problem = requests.update_problem(requests.parse_body(flask.request.get_data(cache=True)), shapes)
        except ValueError as exc:
            problem = str(exc)
        return _bad(problem) if problem else None

    def _bad(reason: str):
        return flask.Response(f"bad request: {reason}\n", status=400, mimetype="text/plain")

    camera_names = lambda: [c.name for c in session.current.cameras]  # noqa: E731 - the layout changes

    def frame_index(value) -> int:
        i = requests.whole(0 if value is None else value, 0, max(0, len(frames) - 1))
        if i is None:
            raise PreventUpdate
        return i

    # ------------------------------------------------------------------ callbacks

    def patch_cameras(p, frame):
        frusta, cams = camera_part()
        p["data"][index["frusta"]] = frusta
        p["data"][index["cameras"]] = cams
        (segs, marks), _ = subject_part(frame or 0)
        p["data"][index["markers"]] = marks
        return p

    @app.callback(
        Output("moved", "data"),
        Output("panel", "children"),
        Output("bars", "figure"),
        Output("status", "children"),
        Output("camera", "options"),
        Output("camera", "value"),
        Input("scene", "clickData"),
        Input("nudge-left", "n_clicks"),
        Input("nudge-right", "n_clicks"),
        Input("nudge-up", "n_clicks"),
        Input("nudge-down", "n_clicks"),
        Input("undo", "n_clicks"),
        Input("reset", "n_clicks"),
        Input("save", "n_clicks"),
        Input("solve", "n_clicks"),
        Input("camera", "value"),
        Input("layout-choice", "value"),
        Input("marker", "value"),
        State("save-path", "value"),
        State("extra", "value"),
        State("moved", "data"),
        prevent_initial_call=True,
    )
    def edit(click, *args):
        save_path, extra, moved = args[-3:]
        trigger = ctx.triggered_id
        moved = requests.whole(moved or 0, 0, 2**53) or 0
        value = ctx.triggered[0]["value"] if ctx.triggered else None
        with lock:
            changed = False
            try:
                if trigger == "scene":
                    points = click.get("points") if isinstance(click, dict) else None
                    pt = points[0] if isinstance(points, list) and points and isinstance(points[0], dict) else {}
                    name = requests.one_of(pt.get("customdata"), camera_names())
                    where = requests.point([pt.get("x"), pt.get("y"), pt.get("z")])
                    if pt.get("curveNumber") == index["cameras"] and name is not None:
                        session.select(name)
                        session.message = f"selected {session.selected}"
                    elif where is not None:
                        changed = session.move_to(where)
                    else:
                        return (no_update,) * 6
                elif trigger and trigger.startswith("nudge-"):
                    changed = session.nudge(trigger.removeprefix("nudge-"))
                elif trigger == "undo":
                    changed = session.undo()
                elif trigger == "reset":
                    session.reset()
                    changed = True
                elif trigger == "save":
                    path = requests.text(save_path or "layout-view.yaml")
                    if path is None:
                        raise PreventUpdate
                    session.save(path)
                elif trigger == "solve":
                    n = requests.whole(extra or 0, 0, MAX_EXTRA)
                    if n is None:
                        raise PreventUpdate
                    session.solve_from_here(n)
                    changed = True
                elif trigger == "camera":
                    if value is not None:
                        name = requests.one_of(value, camera_names())
                        if name is None:
                            raise PreventUpdate
                        session.select(name)
                        session.message = f"selected {session.selected}"
                elif trigger == "layout-choice":
                    choice = requests.whole(value, 0, len(session.layouts) - 1)
                    if choice is None:
                        raise PreventUpdate
                    session.choose(choice)
                    changed = True
                elif trigger == "marker":
                    marker = requests.one_of(value, state["vis"].labels)
                    if marker is None:
                        raise PreventUpdate
                    state["marker"] = marker
                    changed = True
                else:
                    raise PreventUpdate
            except CamplaceError as exc:  # a one-line message in the status, as on the command line
                session.message = f"error: {exc}"
                return no_update, no_update, no_update, session.message, no_update, no_update
            except OSError as exc:
                session.message = f"error: {exc.filename or ''}: {exc.strerror or exc}"
                return no_update, no_update, no_update, session.message, no_update, no_update
            figs = recompute() if changed else state["figs"]
            return (
                (moved or 0) + 1,
                panel(figs),
                bars(state["marker"]) if changed else no_update,
                session.message,
                camera_options(),
                session.selected,
            )

    @app.callback(
        Output("scene", "figure", allow_duplicate=True), Input("moved", "data"), State("frame", "value"), prevent_initial_call=True
    )
    def redraw_cameras(_, frame):
        i = frame_index(frame)
        with lock:
            return patch_cameras(Patch(), i)

    @app.callback(
        Output("scene", "figure", allow_duplicate=True),
        Output("frame-label", "children"),
        Input("frame", "value"),
        prevent_initial_call=True,
    )
    def show_frame(frame):
        i = frame_index(frame)
        with lock:
            (segs, marks), label = subject_part(i)
        p = Patch()
        p["data"][index["segments"]] = segs
        p["data"][index["markers"]] = marks
        return p, label

    @app.callback(
        Output("tick", "disabled"),
        Output("play", "children"),
        Input("play", "n_clicks"),
        State("tick", "disabled"),
        prevent_initial_call=True,
    )
    def play(_, disabled):
        if not isinstance(disabled, bool):
            raise PreventUpdate
        return (not disabled), ("▶ play" if not disabled else "⏸ pause")

    @app.callback(Output("frame", "value"), Input("tick", "n_intervals"), State("frame", "value"), prevent_initial_call=True)
    def step(_, frame):
        return (frame_index(frame) + 1) % max(1, len(frames))

    @app.callback(Output("scene", "figure", allow_duplicate=True), Input("layer", "value"), prevent_initial_call=True)
    def layer(name):
        if requests.one_of(name, layers) is None:
            raise PreventUpdate
        values, top = scene.display_values(omap, name, scale)
        p = Patch()
        for k, s in enumerate(surface_names):
            p["data"][k]["surfacecolor"] = values[s]
            p["data"][k]["cmax"] = top
        return p

    @app.callback(Output("scene", "figure", allow_duplicate=True), Input("scene", "relayoutData"), prevent_initial_call=True)
    def cutaway(relayout):
        cam = relayout.get("scene.camera") if isinstance(relayout, dict) else None
        eye = requests.point(cam.get("eye")) if isinstance(cam, dict) else None
        if eye is None:
            return no_update
        gone = scene.hidden_walls(dict(zip("xyz", eye)), lab, surface_names)
        p = Patch()
        for k, s in enumerate(surface_names):
            p["data"][k]["visible"] = s not in gone
        return p

    app._camplace_session = session  # for tests and notebooks
    return app
