"""The open event streams of an app: a cap on how many, one poller for all, and their end when
the server stops.

``GET /procedures/{id}/events`` takes a slot for as long as its response lasts
(:meth:`EventStreams.slot`); past ``OPSYNTH_MAX_EVENT_STREAMS`` a request is refused with a 503
and ``Retry-After``. When the server is told to stop (``cli/serve.py``'s server calls
:meth:`EventStreams.close` before it waits for open connections), every stream ends at once,
without its ``end`` event, so that a browser's EventSource reconnects to the next server with
``Last-Event-ID`` and a stop never waits for a stream that would last as long as its job.

The streams do not poll the database each: while any is open, one thread of the app (the
poller, :meth:`EventStreams.follow`) asks the store every ``poll_s`` (the smallest of the open
streams') which procedures have new events, one query for all (``Store.new_events``), and
wakes the streams of those; a stream reads its own events only when woken, and once per
keep-alive interval in case a wake-up was missed (on PostgreSQL an event may commit after
one with a higher number). 64 idle streams cost the server 2.4 % of a core instead of
28-33 % when each polled (``python -m opsynth.benchmarks.bench_event_streams``).
"""

from __future__ import annotations

import asyncio
import logging
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Protocol

from opsynth.service.errors import UnavailableError

logger = logging.getLogger(__name__)

# what a refused client is told to wait (seconds): a stream ends with its job, or the client
# that held it goes away, within minutes; a browser's EventSource retries by itself
RETRY_AFTER_S = 10


class EventSource(Protocol):
    """What the poller asks of the store."""

    def new_events(self, after: int | None) -> tuple[int, set[str]]: ...


class Follower:
    """One stream's subscription to the poller: :meth:`wait` returns when the poller saw a
    new event of its procedure, the server stops, or the time is up."""

    def __init__(self, streams: EventStreams, procedure_id: str, poll_s: float) -> None:
        self.streams = streams
        self.procedure_id = procedure_id
        self.poll_s = poll_s
        self.loop = asyncio.get_running_loop()
        self.event = asyncio.Event()

    def wake(self) -> None:
        """Wake the stream (from any thread)."""
        if not self.loop.is_closed():
            self.loop.call_soon_threadsafe(self.event.set)

    async def wait(self, seconds: float) -> bool:
        """Sleep until woken or ``seconds`` have passed; whether it was woken (or the server
        is stopping: see ``streams.closing``)."""
        if self.streams.closing:
            return True
        try:
            await asyncio.wait_for(self.event.wait(), seconds)
        except TimeoutError:
            return False
        self.event.clear()
        return True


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
        self._followers: set[Follower] = set()
        self._poller: threading.Thread | None = None
        self._stop = threading.Event()  # set by close(): the poller ends at once
        self.polls = 0  # the poller's queries so far (for tests and figures)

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

    @contextmanager
    def follow(self, procedure_id: str, poll_s: float, store: EventSource) -> Iterator[Follower]:
        """Subscribe a stream (in its event loop) to the poller, which runs while any stream
        follows: the first subscription starts it on ``store``."""
        follower = Follower(self, procedure_id, poll_s)
        with self._lock:
            self._followers.add(follower)
            if self._poller is None and not self.closing:
                self._poller = threading.Thread(
                    target=self._poll, args=(store,), name="opsynth-event-poller", daemon=True
                )
                self._poller.start()
        try:
            yield follower
        finally:
            with self._lock:
                self._followers.discard(follower)

    def _poll(self, store: EventSource) -> None:
        """The poller: every ``poll_s`` (the smallest of the followers') one query for the
        procedures with new events, whose followers it wakes; it ends when none follows."""
        after: int | None = None
        while True:
            with self._lock:
                if not self._followers or self.closing:
                    self._poller = None
                    return
                interval = min(f.poll_s for f in self._followers)
            if self._stop.wait(interval):
                continue  # closing: the check above ends it
            try:
                newest, changed = store.new_events(after)
            except Exception:  # a database hiccup: the streams' own keep-alive reads go on
                logger.exception("event poller: the store could not be read")
                continue
            self.polls += 1
            with self._lock:
                followers = list(self._followers)
            for f in followers:
                # the first query only learns where the events are: every stream reads once
                if after is None or f.procedure_id in changed:
                    f.wake()
            after = newest

    def close(self) -> None:
        """End every stream at its next step, and refuse new ones (the server is stopping)."""
        with self._lock:
            self.closing = True
            waiters = list(self._waiters)
            followers = list(self._followers)
        self._stop.set()
        for loop, event in waiters:
            if not loop.is_closed():
                loop.call_soon_threadsafe(event.set)
        for f in followers:
            f.wake()
