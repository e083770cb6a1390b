"""A board emulated on a pseudo-terminal: the pty and the board loop's thread.

The static bench's load-cell board and the dynamic bench's torque-control board share
this part: a raw pty whose slave path a client opens with pyserial, a daemon thread
running the board's loop, start/close (or a ``with`` block), unplug by closing the pty.
"""

from __future__ import annotations

import contextlib
import os
import threading
import tty
from typing import Self

__all__ = ["PtyBoard"]


class PtyBoard:
    """Base of the emulated boards; a subclass calls :meth:`_init_pty_board` in its
    ``__init__`` (after its own ``_lock``) and implements :meth:`_run`.

    Hooks: :meth:`_on_open` runs once the pty is open (the board boots: banner or hello),
    :meth:`_on_stop` after the stop is set (wake a loop waiting on something else),
    :meth:`_on_close` before the pty's descriptors close.
    """

    _lock: threading.Lock | threading.RLock

    def _init_pty_board(self, thread_name: str) -> None:
        self._thread_name = thread_name
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._master: int | None = None
        self._slave: int | None = None
        self._path: str | None = None

    # ----------------------------------------------------------------- lifecycle

    def __enter__(self) -> Self:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(self) -> str:
        """Open the pty, boot the board, start its loop; return the pty path."""
        if self._thread is not None:
            return self.path or ""
        self._stop.clear()
        self._open_pty()
        self._thread = threading.Thread(target=self._run, name=self._thread_name, daemon=True)
        self._thread.start()
        return self.path or ""

    def close(self) -> None:
        """Stop the board and close the pty."""
        self._stop.set()
        self._on_stop()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        self._close_pty()

    @property
    def path(self) -> str | None:
        """The pty path a client opens, None while unplugged."""
        return self._path

    # ----------------------------------------------------------------- the pty

    def _open_pty(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        with self._lock:
            self._master, self._slave = master, slave
            self._path = os.ttyname(slave)
        self._on_open()

    def _close_pty(self) -> None:
        with self._lock:
            master, slave = self._master, self._slave
            self._master = self._slave = None
            self._path = None
        self._on_close()
        for fd in (master, slave):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)

    # ----------------------------------------------------------------- hooks

    def _run(self) -> None:
        raise NotImplementedError

    def _on_open(self) -> None:
        """The board boots on a new pty."""

    def _on_stop(self) -> None:
        """The stop is set; the loop may be waiting on something else."""

    def _on_close(self) -> None:
        """The pty is about to close."""
