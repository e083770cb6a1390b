"""Run the app with uvicorn in a background thread (benchmarks, tests, notebooks).

``magsea serve`` runs uvicorn in the foreground; :class:`ServerThread` serves the same
app on a loopback port from inside another program and stops it cleanly.
"""

from __future__ import annotations

import socket
import threading
import time
from types import TracebackType

import uvicorn

from magsea.api.app import create_app
from magsea.config import Settings


class ServerThread:
    """The magsea app served by uvicorn in a thread on ``host`` and a free port.

    Examples
    --------
    ::

        with ServerThread(Settings(data_dir=tmp)) as server:
            httpx.get(server.url + "/api/health")
    """

    def __init__(self, settings: Settings, *, host: str = "127.0.0.1", port: int = 0) -> None:
        self.settings = settings
        self.app = create_app(settings)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._sock.bind((host, port))
        self.host = host
        self.port = int(self._sock.getsockname()[1])
        config = uvicorn.Config(
            self.app, log_level="warning", lifespan="on", ws="websockets-sansio"
        )
        self.server = uvicorn.Server(config)
        self._thread = threading.Thread(
            target=self.server.run, kwargs={"sockets": [self._sock]}, name="magsea-uvicorn"
        )

    @property
    def url(self) -> str:
        """Base URL, e.g. ``http://127.0.0.1:54321``."""
        return f"http://{self.host}:{self.port}"

    @property
    def ws_url(self) -> str:
        """Websocket base URL."""
        return f"ws://{self.host}:{self.port}"

    @property
    def running(self) -> bool:
        """Whether the server thread is alive."""
        return self._thread.is_alive()

    def start(self, timeout: float = 60.0) -> ServerThread:
        """Start serving; return once the app's lifespan has started."""
        self._thread.start()
        deadline = time.monotonic() + timeout
        while not self.server.started:
            if not self._thread.is_alive():
                self._sock.close()
                raise RuntimeError("the magsea server stopped during start-up; see the log")
            if time.monotonic() > deadline:
                self.stop()
                raise RuntimeError("the magsea server did not start in time")
            time.sleep(0.01)
        return self

    def stop(self, timeout: float = 60.0) -> None:
        """Stop serving (running jobs end as interrupted) and wait for the thread."""
        self.server.should_exit = True
        if self._thread.is_alive():
            self._thread.join(timeout)
        self._sock.close()
        if self._thread.is_alive():
            raise RuntimeError("the magsea server did not stop in time")

    def __enter__(self) -> ServerThread:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()
