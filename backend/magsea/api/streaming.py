"""The websocket pump of the benches' live streams (static readings, dynamic frames).

Both acquisitions hand a subscriber (``wait``, ``drain``, ``wake``, ``closed``) that
collects status messages and decimated items from their threads; this sends them until
the client leaves, then unsubscribes and closes.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
from collections.abc import Callable
from typing import Any

from fastapi import WebSocket, WebSocketDisconnect

__all__ = ["pump", "refuse"]


async def refuse(websocket: WebSocket, message: str) -> None:
    """Say why there is no stream (the service is not running) and close (1011)."""
    await websocket.send_text(json.dumps({"type": "error", "message": message}))
    await websocket.close(code=1011)


async def pump(
    websocket: WebSocket,
    sub: Any,
    unsubscribe: Callable[[Any], None],
    batch: Callable[[str, int], str],
) -> None:
    """Send ``sub``'s status messages and item batches until the client disconnects.

    ``batch(items, dropped)`` makes the message of a batch from its items (JSON texts
    joined by commas) and the count the subscriber dropped; it runs as the batch is sent.
    """

    async def watch_close() -> None:
        with contextlib.suppress(WebSocketDisconnect, RuntimeError):
            while True:
                msg = await websocket.receive()
                if msg["type"] == "websocket.disconnect":
                    break
        sub.closed = True
        sub.wake()

    watcher = asyncio.create_task(watch_close())
    try:
        while not sub.closed:
            await sub.wait()
            items, status_json, dropped = sub.drain()
            if status_json is not None:
                await websocket.send_text(status_json)
            if items:
                await websocket.send_text(batch(",".join(items), dropped))
    except (WebSocketDisconnect, RuntimeError, OSError):
        pass
    finally:
        unsubscribe(sub)
        watcher.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await watcher
        with contextlib.suppress(Exception):
            await websocket.close()
