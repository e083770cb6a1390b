"""Fixtures of the dynamic-bench tests: emulated boards on real pseudo-terminals and
pyserial links to them, all closed at the end of each test."""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import pytest

from magsea.bench.dynamic import protocol as P
from magsea.bench.dynamic.emulator import DynamicBoardEmulator, DynamicEmulatorConfig
from magsea.bench.dynamic.link import BoardLink


class Received:
    """Frames and events a link delivered (thread-safe)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.frames: list[P.Frame] = []
        self.events: list[P.Event] = []

    def on_frames(self, frames: Sequence[P.Frame], _t: float) -> None:
        with self._lock:
            self.frames.extend(frames)

    def on_event(self, event: P.Event, _t: float) -> None:
        with self._lock:
            self.events.append(event)

    def snapshot(self) -> list[P.Frame]:
        with self._lock:
            return list(self.frames)


@pytest.fixture
def make_board() -> Iterator[Callable[..., DynamicBoardEmulator]]:
    """Start seeded dynamic-bench emulators; every one is closed at the end."""
    started: list[DynamicBoardEmulator] = []

    def make(**overrides: Any) -> DynamicBoardEmulator:
        emu = DynamicBoardEmulator(DynamicEmulatorConfig(**{"seed": 3, **overrides}))
        emu.start()
        started.append(emu)
        return emu

    yield make
    fds = [fd for emu in started for fd in (emu._master, emu._slave) if fd is not None]
    for emu in started:
        emu.close()
    assert all(not e.running and e.path is None for e in started)
    for fd in fds:  # both ends of every pty are closed (the number may be reused since)
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        assert "pts" not in target and "ptmx" not in target, (fd, target)


@pytest.fixture
def connect() -> Iterator[Callable[[DynamicBoardEmulator], tuple[BoardLink, Received]]]:
    """Open a pyserial link to an emulator's pty; closed at the end."""
    links: list[BoardLink] = []

    def open_link(emu: DynamicBoardEmulator) -> tuple[BoardLink, Received]:
        rec = Received()
        link = BoardLink(emu.path or "", on_frames=rec.on_frames, on_event=rec.on_event)
        link.open()
        links.append(link)
        return link, rec

    yield open_link
    for link in links:
        link.close()
