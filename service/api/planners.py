"""The planner processes the API server runs for why-not: at most OPSYNTH_MAX_PLANNER_PROCESSES
at once (each may take OPSYNTH_PLANNER_MEMORY_MB and OPSYNTH_PLANNER_DEADLINE_S); one more
request is refused with a 503 and ``Retry-After`` instead of starting another child."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

from opsynth.service.errors import UnavailableError

# what a refused client is told to wait (seconds): a why-not plans in well under a second,
# and none lasts past the planner's deadline
RETRY_AFTER_S = 5


class PlannerSlots:
    """The app's running why-not planner processes (``app.state.planner_slots``)."""

    def __init__(self, max_processes: int) -> None:
        self.max_processes = max_processes
        self.running = 0
        self._lock = threading.Lock()

    @contextmanager
    def slot(self) -> Iterator[None]:
        """Hold one planner process's slot; raises :class:`UnavailableError` (503) when all
        are taken."""
        with self._lock:
            if self.running >= self.max_processes:
                raise UnavailableError(
                    f"{self.running} planner processes are running, the most this server runs "
                    f"at once (OPSYNTH_MAX_PLANNER_PROCESSES={self.max_processes}); try again "
                    "later",
                    RETRY_AFTER_S,
                )
            self.running += 1
        try:
            yield
        finally:
            with self._lock:
                self.running -= 1
