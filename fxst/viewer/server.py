"""A meshcat server bound to 127.0.0.1 only, run in a thread of this process.

meshcat's own server (``meshcat.Visualizer()``, ``meshcat-server``) is a subprocess whose web
server listens on every network interface. This one reuses meshcat's ZMQ ↔ WebSocket bridge
(:class:`meshcat.servers.zmqserver.ZMQWebSocketBridge`, which serves the viewer page and
replays the scene to each browser that connects) but binds its web socket and its ZMQ socket to
the loopback address, runs it on an event loop in a daemon thread (no process is started, so
none can be left behind) and stops it with :meth:`MeshcatServer.close`.
"""

from __future__ import annotations

import asyncio
import errno
import socket
import threading
import warnings

import tornado.httpserver
import tornado.netutil
import tornado.web
import zmq

from fxst.errors import PortInUseError

with warnings.catch_warnings():  # meshcat 0.3.2 imports pyzmq's deprecated zmq.eventloop.ioloop
    warnings.filterwarnings("ignore", message="zmq.eventloop.ioloop is deprecated",
                            category=DeprecationWarning)
    import meshcat
    from meshcat.servers.zmqserver import (
        VIEWER_HTML,
        VIEWER_ROOT,
        StaticFileHandlerNoCache,
        WebSocketHandler,
        ZMQWebSocketBridge,
    )
    from meshcat.visualizer import ViewerWindow

__all__ = ["HOST", "DEFAULT_PORT", "PortInUseError", "MeshcatServer"]

HOST = "127.0.0.1"
"""The only address the server listens on."""

DEFAULT_PORT = 7000
"""First web port tried when none is given (meshcat's default); the next 99 are tried after."""

_PORT_TRIES = 100
_REPLY_TIMEOUT_MS = 60_000



def _bind_web_sockets(port: int | None) -> list[socket.socket]:
    """Listening sockets on ``HOST``: exactly ``port`` (0: any free port), or when ``None`` the
    first free port from :data:`DEFAULT_PORT` on."""
    if port is not None:
        if not (isinstance(port, int) and 0 <= port <= 65535):
            raise PortInUseError(f"port {port!r} is not a TCP port number (0 to 65535; 0 picks a "
                             "free one)")
        try:
            return tornado.netutil.bind_sockets(port, address=HOST, family=socket.AF_INET)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise PortInUseError(f"port {port} on {HOST} is already in use; choose another "
                                     "--port, or --port 0 for any free one") from None
            raise PortInUseError(f"cannot listen on {HOST}:{port}: {exc.strerror or exc}") from None
    for p in range(DEFAULT_PORT, DEFAULT_PORT + _PORT_TRIES):
        try:
            return tornado.netutil.bind_sockets(p, address=HOST, family=socket.AF_INET)
        except OSError as exc:
            if exc.errno != errno.EADDRINUSE:
                raise PortInUseError(f"cannot listen on {HOST}:{p}: {exc.strerror or exc}") \
                    from None
    raise PortInUseError(f"ports {DEFAULT_PORT}-{DEFAULT_PORT + _PORT_TRIES - 1} on {HOST} are "
                         "all in use; choose a --port, or --port 0 for any free one")


class _LoopbackApplication(tornado.web.Application):
    """meshcat's web application, listening on sockets bound beforehand (never on 0.0.0.0)."""

    sockets: list[socket.socket] = []
    http_server: tornado.httpserver.HTTPServer | None = None

    def listen(self, port, address=None, **kwargs):  # type: ignore[override]
        server = tornado.httpserver.HTTPServer(self)
        server.add_sockets(self.sockets)
        self.http_server = server
        return server


class _LoopbackBridge(ZMQWebSocketBridge):
    """meshcat's bridge with its web server on pre-bound loopback sockets and its ZMQ socket on
    a free loopback port."""

    def __init__(self, sockets: list[socket.socket]):
        self._sockets = sockets
        port = sockets[0].getsockname()[1]
        super().__init__(zmq_url=f"tcp://{HOST}:*", host=HOST, port=port)
        self.zmq_url = self.zmq_socket.getsockopt_string(zmq.LAST_ENDPOINT)

    def make_app(self) -> tornado.web.Application:
        app = _LoopbackApplication([
            (r"/static/(.*)", StaticFileHandlerNoCache,
             {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML}),
            (r"/", WebSocketHandler, {"bridge": self}),
        ])
        app.sockets = self._sockets
        return app


class _Window(ViewerWindow):
    """A meshcat client window on a server this process runs (no URL printed, one socket, a
    reply timeout so that a dead server raises instead of hanging)."""

    def __init__(self, zmq_url: str, web_url: str):  # noqa: D107 (no super().__init__ on purpose)
        self.server_proc = None
        self.zmq_url = zmq_url
        self.web_url = web_url
        self.connect_zmq()

    def connect_zmq(self) -> None:
        self.zmq_socket = self.context.socket(zmq.REQ)
        self.zmq_socket.setsockopt(zmq.RCVTIMEO, _REPLY_TIMEOUT_MS)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)
        self.zmq_socket.connect(self.zmq_url)

    def close(self) -> None:
        self.zmq_socket.close(linger=0)


class MeshcatServer:
    """meshcat on ``http://127.0.0.1:PORT/static/``, in a thread; a context manager.

    Args:
        port: web port; ``None`` takes the first free one from 7000 (meshcat's default), ``0``
            any free one. A port already in use raises :class:`PortInUseError`.

    Attributes:
        port: the web port listened on. web_url: the page to open. zmq_url: the command socket.
    """

    def __init__(self, port: int | None = None):
        self._sockets = _bind_web_sockets(port)
        self.port: int = self._sockets[0].getsockname()[1]
        self.web_url = f"http://{HOST}:{self.port}/static/"
        self.zmq_url = ""
        self._bridge: _LoopbackBridge | None = None
        self._error: BaseException | None = None
        self._visualizers: list[meshcat.Visualizer] = []
        self._closed = False
        ready = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(ready,), name="fxst-meshcat",
                                        daemon=True)
        self._thread.start()
        ready.wait()
        if self._error is not None:
            self._thread.join()
            for s in self._sockets:
                s.close()
            raise RuntimeError(f"the meshcat server did not start: {self._error}")

    def _run(self, ready: threading.Event) -> None:
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        try:
            self._bridge = _LoopbackBridge(self._sockets)
            self.zmq_url = self._bridge.zmq_url
        except BaseException as exc:  # reported to the constructor
            self._error = exc
            loop.close()
            ready.set()
            return
        ready.set()
        self._bridge.ioloop.start()
        self._bridge.ioloop.close(all_fds=True)

    def _shutdown(self) -> None:
        """Runs on the server's loop: stop listening, close browsers' sockets and ZMQ, stop."""
        bridge = self._bridge
        assert bridge is not None
        server = bridge.app.http_server
        if server is not None:
            server.stop()
        for ws in list(bridge.websocket_pool):
            ws.close()
        bridge.zmq_stream.close(linger=0)
        bridge.ioloop.stop()

    def visualizer(self) -> meshcat.Visualizer:
        """A meshcat client on this server (closed with the server)."""
        if self._closed:
            raise RuntimeError("the meshcat server is closed")
        vis = meshcat.Visualizer(window=_Window(self.zmq_url, self.web_url))
        self._visualizers.append(vis)
        return vis

    @property
    def running(self) -> bool:
        """True while the server's thread runs."""
        return self._thread.is_alive()

    def close(self, timeout_s: float = 10.0) -> None:
        """Stop the server and wait (up to ``timeout_s``) for its thread to end."""
        if self._closed:
            return
        self._closed = True
        for vis in self._visualizers:
            vis.window.close()
        if self._bridge is not None and self._thread.is_alive():
            self._bridge.ioloop.add_callback(self._shutdown)
        self._thread.join(timeout_s)
        for s in self._sockets:
            s.close()

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
