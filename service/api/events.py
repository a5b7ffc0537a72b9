"""The open event streams of an app: a cap on how many, and their end when the server stops.

``GET /procedures/{id}/events`` takes a slot for as long as its response lasts
(:meth:`EventStreams.slot`); past ``OPSYNTH_MAX_EVENT_STREAMS`` a request is refused with a 503
and ``Retry-After``. When the server is told to stop (``cli/serve.py``'s server calls
:meth:`EventStreams.close` before it waits for open connections), every stream ends at once,
without its ``end`` event, so that a browser's EventSource reconnects to the next server with
``Last-Event-ID`` and a stop never waits for a stream that would last as long as its job.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from opsynth.service.errors import UnavailableError

# what a refused client is told to wait (seconds): a stream ends with its job, or the client
# that held it goes away, within minutes; a browser's EventSource retries by itself
RETRY_AFTER_S = 10


class EventStreams:
    """The app's open event streams (``app.state.event_streams``): at most ``max_streams``
    at once; :meth:`close` ends them all (safe from any thread)."""

    def __init__(self, max_streams: int, keepalive_s: float) -> None:
        self.max_streams = max_streams
        self.keepalive_s = keepalive_s
        self.open = 0
        self.closing = False
        self._lock = threading.Lock()
        # the streams waiting for their next poll, each with its event loop
        self._waiters: set[tuple[asyncio.AbstractEventLoop, asyncio.Event]] = set()

    @contextmanager
    def slot(self) -> Iterator[None]:
        """Hold one stream's slot; raises :class:`UnavailableError` (503) when all are taken
        or the server is stopping."""
        with self._lock:
            if self.closing:
                raise UnavailableError(
                    "the server is stopping; reconnect to the next one", RETRY_AFTER_S
                )
            if self.open >= self.max_streams:
                raise UnavailableError(
                    f"{self.open} event streams are open, the most this server keeps at once "
                    f"(OPSYNTH_MAX_EVENT_STREAMS={self.max_streams}); try again later, or poll "
                    "GET /procedures/{id}",
                    RETRY_AFTER_S,
                )
            self.open += 1
        try:
            yield
        finally:
            with self._lock:
                self.open -= 1

    async def wait(self, seconds: float) -> bool:
        """Sleep ``seconds``, or less when :meth:`close` is called; whether it was."""
        if self.closing:
            return True
        waiter = (asyncio.get_running_loop(), asyncio.Event())
        with self._lock:
            self._waiters.add(waiter)
        try:
            if not self.closing:  # a close() between the check above and the add
                await asyncio.wait_for(waiter[1].wait(), seconds)
        except TimeoutError:
            pass
        finally:
            with self._lock:
                self._waiters.discard(waiter)
        return self.closing

    def close(self) -> None:
        """End every stream at its next step, and refuse new ones (the server is stopping)."""
        with self._lock:
            self.closing = True
            waiters = list(self._waiters)
        for loop, event in waiters:
            if not loop.is_closed():
                loop.call_soon_threadsafe(event.set)
