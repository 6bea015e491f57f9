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

__all__ = ["EXTRA", "MissingExtra", "build_app", "listen", "make_server", "require", "serve"]


def build_app(session, **kwargs):
    """The Dash app for a :class:`~camplace.app.session.ViewSession`."""
    from camplace.app.ui import build_app as build

    return build(session, **kwargs)


def serve(app, host: str = "127.0.0.1", port: int = 0, *, on_ready=None, sock=None) -> None:
    """Serve ``app`` on ``host``:``port`` (0: a free port), or on ``sock`` (from
    :func:`listen`), until Ctrl-C or SIGTERM (the server returns; it closes its socket).
    ``on_ready(url)`` is called once the port is bound.  A port that cannot be bound (in
    use, not allowed) raises :class:`OSError`, before anything is printed."""
    server = make_server(app, sock if sock is not None else listen(host, port))
    url = f"http://{host}:{server.port}/"
    if on_ready is not None:
        on_ready(url)
    try:
        server.serve_forever()
    finally:
        server.server_close()


def listen(host: str = "127.0.0.1", port: int = 0):
    """A socket bound to ``host``:``port`` and listening (0: a free port), or the
    :class:`OSError` of a port in use.  Bound here, not by werkzeug, which would print
    its own two lines and exit; the command line says it in one, before any work."""
    import socket

    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as werkzeug does
        sock.bind((host, port))
        sock.listen(128)
    except OSError:
        sock.close()
        raise
    return sock


def make_server(app, sock):
    """Werkzeug's threaded server for ``app`` on ``sock`` (:func:`listen`), which it
    takes over (``sock`` is closed here; the server holds its own copy)."""
    from werkzeug.serving import make_server as werkzeug_server

    host, port = sock.getsockname()[:2]
    try:
        return werkzeug_server(host, port, app.server, threaded=True, fd=sock.fileno())
    finally:
        sock.close()
