"""``camplace view``: the lab in 3-D in the browser, a camera moved by a click, and at
once what it costs on the recorded movements.

- :mod:`~camplace.app.session`: the layout being edited and the panel's figures,
  computed with the code of ``camplace evaluate`` and ``camplace compare`` (no web
  library here).
- :mod:`~camplace.app.scene`: the Plotly figure of the room, map, cameras and subject.
- :mod:`~camplace.app.ui`: the Dash app; :func:`serve` runs it on 127.0.0.1.

Dash and Plotly are an optional extra: ``pip install "camplace[view]"``.
"""

from __future__ import annotations

from camplace.app._extra import EXTRA, MissingExtra, require

__all__ = ["EXTRA", "MissingExtra", "build_app", "require", "serve"]


def build_app(session, **kwargs):
    """The Dash app for a :class:`~camplace.app.session.ViewSession`."""
    from camplace.app.ui import build_app as build

    return build(session, **kwargs)


def serve(app, host: str = "127.0.0.1", port: int = 0, *, on_ready=None) -> None:
    """Serve ``app`` on ``host``:``port`` (0: a free port) until Ctrl-C or SIGTERM
    (the server returns; it closes its socket).  ``on_ready(url)`` is called once the
    port is bound."""
    from werkzeug.serving import make_server

    server = make_server(host, port, app.server, threaded=True)
    url = f"http://{host}:{server.port}/"
    if on_ready is not None:
        on_ready(url)
    try:
        server.serve_forever()
    finally:
        server.server_close()
