"""Planning bounded as a whole: one deadline, and a memory limit in a child process.

``plan`` and ``why_not`` (exported as ``planner.plan`` / ``planner.why_not``) run the
planner in this process under one :class:`~opsynth.planner.solving.Deadline` for the whole
call: the request's ``timeout_s`` (else the base's ``planner.timeout_s``), capped by
``deadline_s``, covers the grounding of every program, every solve and the unsat-core loop.
In-process, a grounding that runs past the deadline is noticed only when it returns.

:class:`PlannerProcess` runs the same calls in a child process, so that nothing a knowledge
base makes the planner do can outlast its limits or stay in the caller's memory: the child
is killed at the deadline (grounding or not; ``PlanningTimeoutError`` naming the stage it was
in), and its address space may grow by at most ``memory_mb`` (``RLIMIT_AS``; past it
``PlanningMemoryError``). The answer comes back as the planner's own objects (``Plan``,
``WhyNot``), and the planner's errors (``InvalidRequestError``, ``Unsatisfiable``,
``PlanningTimeoutError``, ...) are raised again in the caller with their fields and messages;
a child that ends without an answer is a ``PlannerProcessError``. The child's log records
(clingo's warnings among them) are logged again by the caller.

It lives in ``planner`` rather than ``service``: it bounds planner calls and needs nothing
but the planner (the service passes its settings in as numbers), so the child imports only
``opsynth.planner`` and clingo, and ``opsynth plan`` could use it as well.

Children come from multiprocessing's fork server by default, which imports the planner once
and forks each child from it: a call costs a fork and the pickling of the request and the
answer, not an interpreter start. In the API server the fork server is the job backend's (it
has imported the whole pipeline; the memory limit counts from what the child starts with);
a process with none starts one that imports just the planner (:meth:`PlannerProcess.warm`,
before any deadline starts). A process has one fork server for every user, and it reads its
list of imports once, when it starts: :func:`preload_forkserver` keeps that one list (the
planner plus what the job backend asks for) and replaces a running server that lacks a module
(the planner's, started before the backend asked for the pipeline; else every job forked from
it would import torch and SB3 itself). A child ends itself if its caller ends, or is stopped
well past the deadline.

A job's worker has a :class:`PlannerServer` of its own instead (:func:`start_server`, called
as the worker starts, while it has one thread): a child forked from it at once, which stays
single-threaded and forks one planner child per call. So a planner child is never forked
from a process whose other threads (heartbeat, database, logging, torch) may hold a lock at
that moment, and a job pays a fork per call, not a fork server's start (an interpreter and
the planner's imports: 0.4 s of CPU). ``start_method="fork"`` forks from the caller itself,
for callers that know their other threads hold nothing the child needs.
"""

from __future__ import annotations

import contextlib
import gc
import logging
import mmap
import multiprocessing
import os
import pickle
import resource
import signal
import socket
import struct
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection
from typing import Any, TypeVar

from opsynth.planner import selection
from opsynth.planner.errors import (
    PlannerProcessError,
    PlanningError,
    PlanningMemoryError,
    PlanningTimeoutError,
)
from opsynth.planner.explanation import Plan, WhyNot
from opsynth.planner.request import PlanRequest
from opsynth.planner.solving import Deadline, within

logger = logging.getLogger(__name__)

T = TypeVar("T")

DEADLINE_SETTING = "OPSYNTH_PLANNER_DEADLINE_S"
MEMORY_SETTING = "OPSYNTH_PLANNER_MEMORY_MB"
# the child reports its own timeout at the deadline when it is solving; the parent waits this
# much longer for that report before it kills the child (which it does at once when grounding)
KILL_GRACE_S = 0.2
# a child whose caller is stopped (SIGSTOP) ends itself this long after the deadline
ORPHAN_GRACE_S = 2.0
WATCH_INTERVAL_S = 0.05


def deadline_for(request: PlanRequest, deadline_s: float | None = None) -> Deadline:
    """The one deadline of a planning call for ``request``, started now: its ``timeout_s``
    (else the base's ``planner.timeout_s``), capped by ``deadline_s``; the limit that holds is
    the one the timeout error names."""
    own = request.timeout
    if deadline_s is not None and deadline_s < own:
        return Deadline(deadline_s, f"{DEADLINE_SETTING}={deadline_s:g}")
    if request.timeout_s is not None:
        return Deadline(own, f"the request's timeout_s={own:g}")
    return Deadline(own, f"planner.timeout_s={own:g} of knowledge base {request.kb.name!r}")


def plan(request: PlanRequest, *, deadline: Deadline | None = None) -> Plan:
    """``planner.selection.plan`` under one deadline for the whole call (see the module)."""
    with within(deadline or deadline_for(request)):
        return selection.plan(request)


def why_not(
    request: PlanRequest,
    element: str,
    baseline: Plan | None = None,
    *,
    deadline: Deadline | None = None,
) -> WhyNot:
    """``planner.selection.why_not`` under one deadline for the whole call: the baseline
    plan (when not given) and the forced plan share it."""
    with within(deadline or deadline_for(request)):
        return selection.why_not(request, element, baseline)


def next_plans(
    request: PlanRequest, best: Plan, k: int, *, deadline: Deadline | None = None
) -> tuple[Plan, ...]:
    """The next ``k`` plans after ``best`` by the planner's cost: each rejected element
    forced in turn (``why_not``), the distinct ones, cheapest first. All share one deadline;
    when it passes, the plans found by then."""
    forced: list[Plan] = []
    with within(deadline or deadline_for(request)):
        for alt in best.alternatives:
            try:
                answer = selection.why_not(request, alt.element, best)
            except PlanningTimeoutError as exc:
                logger.warning("candidate plans: %s; going on with the %d found", exc, len(forced))
                break
            except PlanningError:
                continue
            if answer.forced_plan is not None and answer.forced_plan.elements != best.elements:
                forced.append(answer.forced_plan)
    forced.sort(key=lambda p: p.cost)
    unique: list[Plan] = []
    for p in forced:
        if all(p.elements != q.elements for q in unique):
            unique.append(p)
    return tuple(unique[:k])


# --- the child process -----------------------------------------------------------------------


class _ToParent(logging.Handler):
    """The child's log records, sent to the parent to be logged there."""

    def __init__(self, conn: Connection) -> None:
        super().__init__()
        self.conn = conn

    def emit(self, record: logging.LogRecord) -> None:
        with contextlib.suppress(Exception):  # a log record is never worth the answer
            self.conn.send(("log", record.name, record.levelno, record.getMessage()))


def _address_space() -> int:
    """Bytes of this process's address space (VmSize), 0 if /proc cannot tell."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def _limit_memory(memory_mb: int) -> None:
    """Let the address space grow by ``memory_mb`` MB from what it is now (RLIMIT_AS)."""
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    soft = _address_space() + memory_mb * 2**20
    if hard != resource.RLIM_INFINITY:
        soft = min(soft, hard)
    resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def _identity(pid: int) -> str | None:
    """Process ``pid``'s start time (from /proc: a pid reused later has another), None if it
    has ended (gone, or a zombie)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rpartition(")")[2].split()
    except OSError:
        return None
    return None if fields[0] in ("Z", "X") else fields[19]


def _watch(
    caller: tuple[int, str | None], hard_deadline: float, used: Any, origin: list[int]
) -> None:
    """End the child when its caller has ended or long past the deadline; keep the most
    address space it has added (since ``origin[0]``, once set) in ``used``. (The caller, not
    the parent: a fork server's child is the fork server's, which lives as long as any.)"""
    pid, started = caller
    while True:
        if _identity(pid) != started or time.monotonic() > hard_deadline:
            os._exit(4)
        if origin[0]:
            used.value = max(used.value, _address_space() - origin[0])
        time.sleep(WATCH_INTERVAL_S)


# what a failed allocation looks like when it does not come as MemoryError: clingo's own
# bad_alloc, a solver thread that cannot get its stack (EAGAIN)
_NO_MEMORY = ("bad_alloc", "Resource temporarily unavailable", "Cannot allocate memory")
# a child that dies of a signal after adding this share of its memory limit ran out of it
# (glibc aborts when a new thread cannot get its thread-local storage)
_NEAR_LIMIT = 0.75


def _portable(exc: BaseException) -> tuple[str, Any]:
    """An error as a message the parent can raise again: the planner's errors whole (class,
    args, fields: their constructors take other arguments than ``args``), anything else as
    its type, text and traceback."""
    if isinstance(exc, PlanningError):
        return ("error", (type(exc), exc.args, dict(vars(exc))))
    text = "".join(traceback.format_exception(exc))
    return ("crash", (type(exc).__name__, str(exc), text))


def _child(
    conn: Connection,
    target: Callable[..., Any],
    args: tuple[Any, ...],
    limit: tuple[float, str, float],
    memory_mb: int | None,
    level: int,
    used: Any,
    caller: tuple[int, str | None],
) -> None:
    seconds, name, remaining = limit
    deadline = Deadline(
        seconds,
        name,
        at=time.monotonic() + remaining,
        on_stage=lambda stage: conn.send(("stage", stage)),
    )
    hard_deadline = deadline.at + KILL_GRACE_S + ORPHAN_GRACE_S
    origin = [0]
    watch = threading.Thread(
        target=_watch,
        args=(caller, hard_deadline, used, origin),
        name="opsynth-planner-watch",
        daemon=True,
    )
    watch.start()
    root = logging.getLogger()
    root.handlers[:] = [_ToParent(conn)]
    root.setLevel(level)
    if memory_mb is not None:
        origin[0] = _address_space()
        _limit_memory(memory_mb)
    message: tuple[str, Any] | None = None
    try:
        with within(deadline):
            message = ("ok", target(*args))
    except MemoryError as exc:
        if memory_mb is None:
            message = _portable(exc)
        # else: below, once the frames (and the ground program in them) are freed
    except RuntimeError as exc:
        if memory_mb is None or not any(m in str(exc) for m in _NO_MEMORY):
            message = _portable(exc)
    except BaseException as exc:  # the child's boundary: everything goes back
        message = _portable(exc)
    if message is None:
        assert memory_mb is not None
        message = _portable(PlanningMemoryError(deadline.stage, memory_mb, _memory(memory_mb)))
    try:
        conn.send(message)
    except Exception as exc:  # e.g. an answer that does not pickle
        conn.send(_portable(PlannerProcessError(f"the planner's answer could not be sent: {exc}")))
    conn.close()


def _memory(memory_mb: int | None) -> str:
    return f"{MEMORY_SETTING}={memory_mb}"


def _rebuilt(cls: type[BaseException], args: tuple[Any, ...], fields: dict[str, Any]) -> Any:
    exc = cls.__new__(cls)
    exc.args = args
    exc.__dict__.update(fields)
    return exc


def _signal_name(code: int | None) -> str:
    if code is None or code >= 0:
        return f"exit code {code}"
    try:
        return f"signal {signal.Signals(-code).name}"
    except ValueError:
        return f"signal {-code}"


class _Child:
    """A running planner child as :meth:`PlannerProcess.call` sees it: a multiprocessing
    process, or one a :class:`PlannerServer` forked (see ``_ServedChild``)."""

    def __init__(self, proc: multiprocessing.process.BaseProcess, used: Any) -> None:
        self.proc = proc
        self._used = used
        self.pid = proc.pid

    @property
    def exitcode(self) -> int | None:
        return self.proc.exitcode

    def kill(self) -> None:
        self.proc.kill()

    def join(self, timeout: float | None = None) -> None:
        self.proc.join(timeout)

    def is_alive(self) -> bool:
        return self.proc.is_alive()

    def used(self) -> int:
        """Bytes of address space the child added, at most (its watch thread's reckoning)."""
        return int(self._used.value)


class _SharedInt:
    """An integer in shared memory (an anonymous shared mapping made before the fork), with
    the ``value`` of a ``multiprocessing.Value``."""

    def __init__(self, memory: mmap.mmap) -> None:
        self._memory = memory

    @property
    def value(self) -> int:
        return int(struct.unpack_from("q", self._memory)[0])

    @value.setter
    def value(self, v: int) -> None:
        struct.pack_into("q", self._memory, 0, v)


def _threads() -> int:
    """Threads of this process, native ones included (from /proc), else Python's count."""
    try:
        return len(os.listdir("/proc/self/task"))
    except OSError:
        return threading.active_count()


def _run_served(fd: int, payload: bytes, used: mmap.mmap) -> None:
    conn = Connection(fd, readable=False)
    target, args, limit, memory_mb, level, caller = pickle.loads(payload)
    _child(conn, target, args, limit, memory_mb, level, _SharedInt(used), caller)


def _serve(sock: socket.socket) -> None:
    """The planner server's loop: per call, the write end of the answer's pipe (passed as a
    file descriptor) and the pickled call; fork a child that runs it, tell its pid, wait for
    it, tell its exit code and the memory it added. It ends when its caller closes the socket
    (or ends). It never starts a thread and never unpickles a call itself."""
    conn = Connection(os.dup(sock.fileno()))
    # what this process holds (the worker's imports) is left out of the children's garbage
    # collections, which would otherwise touch, and so copy, every page of it
    gc.freeze()
    while True:
        data, fds, _, _ = socket.recv_fds(sock, 1, 1)
        if not data or not fds:
            return
        payload = conn.recv_bytes()
        used = mmap.mmap(-1, 8)
        pid = os.fork()
        if pid == 0:  # the planner child
            code = 0
            try:
                sock.close()
                conn.close()
                _run_served(fds[0], payload, used)
            except BaseException:
                code = 1
            os._exit(code)
        os.close(fds[0])
        conn.send(pid)
        _, status = os.waitpid(pid, 0)
        conn.send((os.waitstatus_to_exitcode(status), _SharedInt(used).value))
        used.close()


class _ServedChild(_Child):
    """A planner child a :class:`PlannerServer` forked: killed by pid, its end (exit code,
    memory added) told by the server, which reaps it."""

    def __init__(self, server: Connection, pid: int, answer: Connection) -> None:
        self._server = server
        self.pid: int | None = pid
        self._pid = pid
        self.answer = answer  # the read end of the child's pipe
        self._exitcode: int | None = None
        self._added = 0
        self._ended = False

    @property
    def exitcode(self) -> int | None:
        return self._exitcode

    def kill(self) -> None:
        self.join(0)
        if not self._ended:  # not reaped yet, so the pid is still the child's
            with contextlib.suppress(ProcessLookupError):
                os.kill(self._pid, signal.SIGKILL)

    def join(self, timeout: float | None = None) -> None:
        if self._ended:
            return
        try:
            if timeout is not None and not self._server.poll(timeout):
                return
            self._exitcode, self._added = self._server.recv()
        except (EOFError, OSError):  # the server has gone: so has the child
            pass
        self._ended = True

    def is_alive(self) -> bool:
        self.join(0)
        return not self._ended

    def used(self) -> int:
        self.join(1.0)
        return self._added


class PlannerServer:
    """A single-threaded child of this process that forks one planner child per call (see
    the module docstring). Start it while this process has one thread: its children are
    forks of it, so of this process as it was then. It ends when :meth:`close` is called
    or this process ends. Calls through one server run one at a time."""

    def __init__(self, *, require_one_thread: bool = True) -> None:
        threads = _threads()
        if require_one_thread and threads > 1:
            raise RuntimeError(
                f"a planner server is started while its process has one thread ({threads} now)"
            )
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
        pid = os.fork()
        if pid == 0:  # the server
            code = 0
            try:
                ours.close()
                _serve(theirs)
            except BaseException:
                code = 1
            os._exit(code)
        theirs.close()
        self.pid = pid
        self.owner = os.getpid()
        self._sock = ours
        self._conn = Connection(os.dup(ours.fileno()))
        self.lock = threading.Lock()
        self._closed = False

    def alive(self) -> bool:
        """Whether the server runs (and is this process's: a fork's copy is not)."""
        if self._closed or os.getpid() != self.owner:
            return False
        try:
            done, _ = os.waitpid(self.pid, os.WNOHANG)
        except ChildProcessError:
            return False
        return done == 0

    def start(self, call: tuple[Any, ...]) -> _ServedChild:
        """Fork a planner child for ``call`` (``_child``'s arguments but the first and the
        shared counter); the caller holds :attr:`lock` until the child has ended."""
        payload = pickle.dumps(call)
        answer_r, answer_w = os.pipe()
        try:
            try:
                socket.send_fds(self._sock, [b"c"], [answer_w])
                self._conn.send_bytes(payload)
                pid = self._conn.recv()
            finally:
                os.close(answer_w)
        except (EOFError, OSError) as exc:
            os.close(answer_r)
            raise PlannerProcessError(f"the planner server {self.pid} has ended ({exc})") from exc
        return _ServedChild(self._conn, pid, Connection(answer_r, writable=False))

    def close(self) -> None:
        """End the server (it ends by itself when this process does)."""
        if self._closed or os.getpid() != self.owner:
            return
        self._closed = True
        self._conn.close()
        self._sock.close()
        with contextlib.suppress(ChildProcessError):
            os.waitpid(self.pid, 0)


_server: PlannerServer | None = None
# the multiprocessing fork server known to have finished its imports (its pid)
_ready_forkserver: int | None = None
# What every fork server of this process imports before it forks a child ("__main__",
# multiprocessing's default, which Python 3.11 skips: each child runs the main module's top
# level, as spawned ones do).
PLANNER_PRELOAD = ("__main__", "opsynth.planner")
# the running fork server started by preload_forkserver, and the modules it imports
_preloaded: tuple[int | None, tuple[str, ...]] = (None, ())


def preload_forkserver(modules: Sequence[str] = (), *, replace: bool = False) -> None:
    """Start this process's fork server, if none runs, importing the planner, ``modules`` and
    what earlier calls asked for: one list for every user of the server. With ``replace``, a
    server that runs without one of them is stopped (once the children it forked have ended,
    as multiprocessing's own ``_stop`` waits) and a new one started with the whole list; the
    job backend asks so as it starts, for a fork server started by the planner alone would
    have every job import the pipeline (torch, SB3: seconds of CPU) by itself."""
    from multiprocessing import forkserver

    global _preloaded
    # its private fields (typeshed lists none): the running server's pid, the list it was given
    server: Any = forkserver._forkserver
    known_pid, known = _preloaded
    running = server._forkserver_pid
    wanted = tuple(dict.fromkeys((*PLANNER_PRELOAD, *known, *modules)))
    if running is not None:
        # a server started elsewhere imports what its context was told when it started
        started_with = known if running == known_pid else tuple(server._preload_modules)
        if not replace or set(wanted) <= set(started_with):
            return
        logger.info(
            "fork server %d imports %s, not %s: starting another",
            running,
            ", ".join(started_with),
            ", ".join(m for m in wanted if m not in started_with),
        )
        server._stop()
    multiprocessing.get_context("forkserver").set_forkserver_preload(list(wanted))
    forkserver.ensure_running()
    _preloaded = (server._forkserver_pid, wanted)


def start_server() -> PlannerServer | None:
    """Start this process's planner server, if it has none (a job's worker calls this first,
    while it has one thread); None, with a warning, if it cannot (other threads run)."""
    global _server
    if _server is not None and _server.alive():
        return _server
    try:
        _server = PlannerServer()
    except (RuntimeError, OSError) as exc:
        logger.warning("no planner server in process %d: %s", os.getpid(), exc)
        _server = None
    return _server


def this_server() -> PlannerServer | None:
    """This process's planner server (:func:`start_server`) if it runs, else None."""
    server = _server
    return server if server is not None and server.alive() else None


class PlannerProcess:
    """Planner calls in a child process, killed at their deadline, with ``memory_mb`` MB of
    address space to grow by (None: no memory limit); ``deadline_s`` caps each call's
    deadline (None: the request's own timeout alone). The children come from ``server`` when
    given (a :class:`PlannerServer`), else from ``start_method``'s multiprocessing context.
    See the module docstring."""

    def __init__(
        self,
        deadline_s: float | None = None,
        memory_mb: int | None = None,
        start_method: str = "forkserver",
        server: PlannerServer | None = None,
    ) -> None:
        self.deadline_s = deadline_s
        self.memory_mb = memory_mb
        self.server = server
        self._ctx = multiprocessing.get_context(start_method)
        self.last_pid: int | None = None  # the child of the latest call (for tests, logs)

    def warm(self) -> None:
        """Start the fork server if it is not running, and wait until it is ready (a cold
        start imports the planner in it, a few tenths of a second; the job backend's imports
        the pipeline, seconds: no deadline should pay either)."""
        global _ready_forkserver
        if self.server is not None or self._ctx.get_start_method() != "forkserver":
            return
        from multiprocessing import forkserver

        server = forkserver._forkserver
        running = getattr(server, "_forkserver_pid", None)
        if running is not None and running == _ready_forkserver:
            return
        if running is None:
            # a new one imports the planner and whatever the job backend asked for
            preload_forkserver()
        # else it keeps its preload (the job backend's has imported the whole pipeline, the
        # planner with it), which it may still be importing; either way one child waits for
        # the imports to finish
        proc = self._ctx.Process(target=os.getpid)  # type: ignore[attr-defined]
        proc.start()
        proc.join()
        _ready_forkserver = getattr(server, "_forkserver_pid", None)

    def deadline(self, request: PlanRequest) -> Deadline:
        """The one deadline for a planning call (or stage) on ``request``, started now, after
        the fork server is warm."""
        self.warm()
        return deadline_for(request, self.deadline_s)

    def plan(self, request: PlanRequest, *, deadline: Deadline | None = None) -> Plan:
        """``planner.plan`` in a child; ``deadline`` may be shared with other calls."""
        deadline = deadline or self.deadline(request)
        result: Plan = self.call(selection.plan, (request,), deadline)
        return result

    def why_not(
        self,
        request: PlanRequest,
        element: str,
        baseline: Plan | None = None,
        *,
        deadline: Deadline | None = None,
    ) -> WhyNot:
        """``planner.why_not`` in a child; ``deadline`` may be shared with other calls."""
        deadline = deadline or self.deadline(request)
        # the request is the child's to plan; a baseline travels as it is
        result: WhyNot = self.call(selection.why_not, (request, element, baseline), deadline)
        return result

    def next_plans(
        self, request: PlanRequest, best: Plan, k: int, *, deadline: Deadline | None = None
    ) -> tuple[Plan, ...]:
        """:func:`next_plans` in one child; ``deadline`` may be shared with other calls."""
        deadline = deadline or self.deadline(request)
        result: tuple[Plan, ...] = self.call(next_plans, (request, best, k), deadline)
        return result

    def call(self, target: Callable[..., T], args: tuple[Any, ...], deadline: Deadline) -> T:
        """``target(*args)`` in a child under ``deadline``; ``target`` must be importable by
        name in the child (a module-level function of ``opsynth.planner``: the fork server
        has imported the planner, nothing else)."""
        deadline.check("the start of the planner process")
        level = logging.getLogger("opsynth").getEffectiveLevel()
        limit = (deadline.seconds, deadline.limit, deadline.remaining())
        caller = (os.getpid(), _identity(os.getpid()))
        if self.server is not None:
            with self.server.lock:
                served = self.server.start((target, args, limit, self.memory_mb, level, caller))
                return self._finish(served.answer, served, deadline)
        self.warm()
        parent_conn, child_conn = self._ctx.Pipe(duplex=False)
        used = self._ctx.Value("q", 0, lock=False)  # bytes the child added (shared memory)
        proc = self._ctx.Process(  # type: ignore[attr-defined]
            target=_child,
            args=(child_conn, target, args, limit, self.memory_mb, level, used, caller),
            name="opsynth-planner",
            daemon=False,
        )
        proc.start()
        child_conn.close()
        return self._finish(parent_conn, _Child(proc, used), deadline)

    def _finish(self, conn: Connection, child: _Child, deadline: Deadline) -> Any:
        self.last_pid = child.pid
        try:
            return self._answer(conn, child, deadline)
        finally:
            if child.is_alive():
                child.kill()
            child.join()
            conn.close()

    def _answer(self, conn: Connection, child: _Child, deadline: Deadline) -> Any:
        stage = "the start of the planner process"
        while True:
            left = deadline.remaining() + KILL_GRACE_S
            if left <= 0 or not conn.poll(left):
                child.kill()  # grounding cannot be interrupted: the child goes, whatever it does
                raise PlanningTimeoutError(stage, deadline.seconds, deadline.limit)
            try:
                kind, payload = conn.recv()
            except EOFError:
                child.join(1.0)
                memory_mb = self.memory_mb
                if memory_mb and child.used() >= _NEAR_LIMIT * memory_mb * 2**20:
                    raise PlanningMemoryError(stage, memory_mb, _memory(memory_mb)) from None
                raise PlannerProcessError(
                    f"the planner process ended without an answer ({_signal_name(child.exitcode)})"
                    f" during {stage}"
                    + (f" (memory limit {_memory(self.memory_mb)})" if self.memory_mb else "")
                ) from None
            if kind == "stage":
                stage = payload
                deadline.stage = payload
            elif kind == "log":
                name, levelno, text = payload
                logging.getLogger(name).log(levelno, "%s", text)
            elif kind == "ok":
                return payload
            elif kind == "error":
                raise _rebuilt(*payload)
            else:
                name, text, trace = payload
                logger.error("the planner process failed:\n%s", trace)
                raise PlannerProcessError(f"the planner process failed: {name}: {text}")


__all__ = [
    "DEADLINE_SETTING",
    "MEMORY_SETTING",
    "PLANNER_PRELOAD",
    "PlannerProcess",
    "PlannerServer",
    "deadline_for",
    "next_plans",
    "plan",
    "preload_forkserver",
    "start_server",
    "this_server",
    "why_not",
]
