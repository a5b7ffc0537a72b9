"""The knowledge bases a service (or the CLI) can use: bundled ones and uploaded ones, by id.

One owner for resolving, loading, listing, uploading and reading documents, with one
tag-check rule (:func:`known_tags_for`). The API routes, the web client's document pages, the
pipeline and the CLI all go through :class:`KnowledgeBaseRepository`.

Layout: a bundled base is ``opsynth/knowledge/bases/<id>/base.yaml`` (shipped in the package);
an uploaded one is ``<knowledge_dir>/<id>/base.yaml`` with its documents beside it. An
uploaded id never shadows a bundled one and a stored base is never overwritten.
"""

from __future__ import annotations

import logging
import re
import shutil
import tempfile
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path, PurePosixPath

from opsynth.knowledge import (
    Document,
    KnowledgeBase,
    KnowledgeError,
    LintIssue,
    bundled_bases,
    lint_knowledge_base,
    load_knowledge_base,
    paired_simulator,
    resolve_base,
)
from opsynth.service.errors import (
    ConflictError,
    InvalidInputError,
    LintFailedError,
    NotFoundError,
    TooLargeError,
)
from opsynth.simulator.plants import PlantError, available_plants, get_plant

logger = logging.getLogger(__name__)

BASE_FILE = "base.yaml"
ID_PATTERN = re.compile(r"[a-z0-9][a-z0-9_-]{0,62}")  # used with fullmatch: at most 63 bytes
STAGING_PREFIX = "."  # staging and deletion folders: never an id (ids start [a-z0-9])
STALE_STAGING_S = 600.0  # a staging folder untouched this long was left by a crash
EXCERPT_CHARS = 200  # what an error message quotes of the input at most


@dataclass(frozen=True)
class UploadLimits:
    """The bounds of uploaded knowledge bases; the service sets them from its settings
    (``OPSYNTH_MAX_UPLOAD_*``, ``OPSYNTH_MAX_UPLOADED_BASES``; docs/service.md, "Limits")."""

    files: int = 64  # files per uploaded base
    file_bytes: int = 2_000_000  # UTF-8 bytes per file
    base_bytes: int = 8_000_000  # UTF-8 bytes of all of a base's files
    bases: int = 100  # uploaded bases stored at once


def quoted(text: str, limit: int = EXCERPT_CHARS) -> str:
    """``repr(text)`` cut to about ``limit`` characters, lone surrogates escaped: what an
    error message may quote of the input."""
    safe = text.encode("utf-8", "backslashreplace").decode("utf-8")
    return repr(safe) if len(safe) <= limit else repr(safe[:limit]) + "..."


def simulator_tags(simulator: str) -> frozenset[str]:
    """The tags of the signal table of the plant registered as ``simulator`` (the id a base
    names in ``paired_simulator``); :class:`~opsynth.simulator.plants.PlantError` if there is
    no such plant or it does not load."""
    return frozenset(s.tag for s in get_plant(simulator).signals)


class UnknownKnowledgeBaseError(NotFoundError):
    """No bundled or uploaded base has this id; the message lists the known ones."""


class BrokenKnowledgeBaseError(NotFoundError):
    """A stored base that no longer loads: it is not served (``issues`` says why)."""

    def __init__(self, message: str, issues: tuple[LintIssue, ...]) -> None:
        super().__init__(message)
        self.issues = issues


class UnknownDocumentError(NotFoundError):
    """The base has no reference document with this id; the message lists its documents."""


class KnowledgeBaseExistsError(ConflictError):
    """An upload under an id that is taken (bundled or uploaded)."""


class InvalidUploadError(InvalidInputError):
    """An upload whose id or file list is wrong; ``loc`` names the field or the file."""


class UnknownSimulatorError(KnowledgeError):
    """A base paired with a simulator this installation does not have."""


@dataclass(frozen=True)
class KnowledgeBaseInfo:
    """What a listing shows of one base, without its rules and documents."""

    id: str
    title: str
    version: str
    origin: str  # "bundled" | "uploaded"
    rules: int  # number of rules
    malfunctions: int  # number of malfunctions described
    paired_simulator: str | None


def known_tags_for(source: str | Path) -> frozenset[str] | None:
    """The tag-check rule, the same for every caller: a base's tags are checked against the
    signal table of the simulator it names in ``paired_simulator``; a base that names none is
    a planner-only base and its tags are not checked against any simulator. Raises
    :class:`UnknownSimulatorError` for a simulator this installation does not have."""
    simulator = paired_simulator(source)
    if simulator is None:
        return None
    try:
        return simulator_tags(simulator)
    except PlantError as exc:
        known = ", ".join(available_plants())
        reason = (
            f"is not a simulator of this installation; known: {known}"
            if simulator not in available_plants()
            else f"does not load: {exc}"
        )
        raise UnknownSimulatorError(
            [
                LintIssue(
                    "unknown-simulator",
                    f"paired_simulator {simulator!r} {reason}",
                    str(resolve_base(source)),
                )
            ]
        ) from exc


def load_source(source: str | Path) -> KnowledgeBase:
    """The base at ``source`` (bundled name, directory or base.yaml), checked by the tag rule.
    Raises ``KnowledgeError`` with file and line."""
    return load_knowledge_base(source, known_tags=known_tags_for(source))


def lint_source(source: str | Path) -> tuple[LintIssue, ...]:
    """Every problem of the base at ``source`` under the tag rule; () if clean."""
    try:
        tags = known_tags_for(source)
    except KnowledgeError as exc:
        return exc.issues
    return lint_knowledge_base(source, known_tags=tags)


class KnowledgeBaseRepository:
    """Bundled bases plus the uploaded ones in ``knowledge_dir`` (None: bundled only).

    Loaded bases are cached per repository, keyed by the modification times and sizes of
    the base's files, so listing and reading a base that has not changed does not reload it
    (nor re-check one that does not load). Uploads are bounded by ``limits``.
    """

    def __init__(
        self, knowledge_dir: Path | None = None, limits: UploadLimits | None = None
    ) -> None:
        self.knowledge_dir = knowledge_dir
        self.limits = limits or UploadLimits()
        self._cache: dict[Path, tuple[tuple[int, ...], KnowledgeBase | KnowledgeError]] = {}
        self._lock = threading.Lock()

    # -- finding ---------------------------------------------------------------------------

    def uploaded(self) -> list[str]:
        """Ids of the uploaded bases, sorted."""
        root = self.knowledge_dir
        if root is None or not root.is_dir():
            return []
        return sorted(
            p.name
            for p in root.iterdir()
            if ID_PATTERN.fullmatch(p.name) and (p / BASE_FILE).is_file()
        )

    def names(self) -> list[str]:
        """Every id this repository serves: bundled first, then uploaded."""
        bundled = list(bundled_bases())
        return bundled + [n for n in self.uploaded() if n not in bundled]

    def origin(self, name: str) -> str:
        """``bundled`` or ``uploaded``; raises :class:`UnknownKnowledgeBaseError`."""
        self.resolve(name)
        return "bundled" if name in bundled_bases() else "uploaded"

    def resolve(self, name: str) -> Path:
        """The ``base.yaml`` of base ``name``; raises :class:`UnknownKnowledgeBaseError`."""
        if ID_PATTERN.fullmatch(name):
            if name in bundled_bases():
                return resolve_base(name)
            if self.knowledge_dir is not None:
                path = self.knowledge_dir / name / BASE_FILE
                if path.is_file():
                    return path
        known = ", ".join(self.names())
        raise UnknownKnowledgeBaseError(f"unknown knowledge base {quoted(name)}; known: {known}")

    def source(self, name_or_path: str) -> str | Path:
        """For the CLI: the ``base.yaml`` of a base this repository serves by that id, else
        the argument itself (a directory or file, for :func:`load_source` or
        :func:`lint_source`)."""
        if name_or_path in self.names():
            return self.resolve(name_or_path)
        return name_or_path

    # -- loading ---------------------------------------------------------------------------

    def load(self, name: str) -> KnowledgeBase:
        """Base ``name``, checked by the tag rule. Raises :class:`UnknownKnowledgeBaseError`
        or :class:`BrokenKnowledgeBaseError` (the first problem, with file and line)."""
        path = self.resolve(name)
        stamp = _stamp(path.parent)
        with self._lock:
            hit = self._cache.get(path)
        if hit is None or hit[0] != stamp:
            loaded: KnowledgeBase | KnowledgeError
            try:
                loaded = load_source(path)
            except KnowledgeError as exc:  # kept too: a broken base is not re-checked
                loaded = exc
            hit = (stamp, loaded)
            with self._lock:
                self._cache[path] = hit
        found = hit[1]
        if isinstance(found, KnowledgeError):
            raise BrokenKnowledgeBaseError(f"knowledge base {name!r}: {found}", found.issues)
        return found

    def list(self) -> list[KnowledgeBaseInfo]:
        """Every base that loads, bundled first; one that does not is left out (and logged)."""
        out = []
        for name in self.names():
            try:
                kb = self.load(name)
            except BrokenKnowledgeBaseError as exc:
                logger.warning("knowledge base %s not listed: %s", name, exc)
                continue
            out.append(self._info(name, kb))
        return out

    def document(self, name: str, doc_id: str) -> tuple[KnowledgeBase, Document]:
        """Base ``name`` and its reference document ``doc_id``; raises
        :class:`UnknownDocumentError` naming the base's documents."""
        kb = self.load(name)
        for doc in kb.documents:
            if doc.id == doc_id:
                return kb, doc
        known = ", ".join(d.id for d in kb.documents)
        raise UnknownDocumentError(
            f"knowledge base {name!r} has no document {quoted(doc_id)}; known: {known}"
        )

    def _info(self, name: str, kb: KnowledgeBase) -> KnowledgeBaseInfo:
        return KnowledgeBaseInfo(
            id=name,
            title=kb.title,
            version=kb.version,
            origin="bundled" if name in bundled_bases() else "uploaded",
            rules=len(kb.rules),
            malfunctions=len(kb.malfunctions),
            paired_simulator=kb.paired_simulator,
        )

    # -- uploading -------------------------------------------------------------------------

    def upload(self, base_id: str, files: Mapping[str, str]) -> KnowledgeBaseInfo:
        """Store a new base from its files (relative path -> text) once it passes lint.

        The base must be paired with a simulator of this installation (the service runs
        it), its files are relative ``.yaml``/``.md`` paths within :attr:`limits` (files per
        base, UTF-8 bytes per file and per base), and at most ``limits.bases`` uploaded bases
        are stored at once. Raises :class:`InvalidUploadError` (422, naming the id or file),
        :class:`TooLargeError` (413, naming the limit), :class:`KnowledgeBaseExistsError` or
        :class:`LintFailedError` (every problem, files relative to the base).
        """
        if self.knowledge_dir is None:
            raise ConflictError("this repository has no folder for uploaded knowledge bases")
        if not ID_PATTERN.fullmatch(base_id):
            raise InvalidUploadError(
                ("body", "id"),
                "id must be 1 to 63 lower-case letters, digits, - and _, starting with a "
                "letter or digit",
            )
        if base_id in self.names():
            raise KnowledgeBaseExistsError(
                f"knowledge base {base_id!r} exists already; choose a new id "
                "(stored bases are never overwritten)"
            )
        if BASE_FILE not in files:
            raise InvalidUploadError(("body", "files"), "files must contain base.yaml")
        rels = _check_files(files, self.limits)
        self._check_room()
        self.knowledge_dir.mkdir(parents=True, exist_ok=True)
        staging = Path(
            tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}{base_id}-", dir=self.knowledge_dir)
        )
        try:
            for name, text in files.items():
                target = staging / rels[name]
                try:
                    target.parent.mkdir(parents=True, exist_ok=True)
                    target.write_text(text, encoding="utf-8")
                except OSError as exc:
                    raise InvalidUploadError(
                        ("body", "files", name), f"cannot store this file: {exc.strerror or exc}"
                    ) from None
            issues = _upload_issues(staging)
            if issues:
                root = str(staging) + "/"
                raise LintFailedError([replace(i, file=i.file.replace(root, "")) for i in issues])
            final = self.knowledge_dir / base_id
            with self._lock:  # the count again, and the rename, one upload at a time
                self._check_room()
                try:
                    staging.rename(final)
                except OSError:  # another upload of the same id won the race
                    raise KnowledgeBaseExistsError(
                        f"knowledge base {base_id!r} exists already; choose a new id"
                    ) from None
        finally:
            if staging.exists():
                shutil.rmtree(staging, ignore_errors=True)
        logger.info("knowledge base %s uploaded (%d files)", base_id, len(files))
        return self._info(base_id, self.load(base_id))

    def _check_room(self) -> None:
        stored = len(self.uploaded())
        if stored >= self.limits.bases:
            raise TooLargeError(
                f"{stored} uploaded knowledge bases are stored, the most there may be "
                f"(OPSYNTH_MAX_UPLOADED_BASES={self.limits.bases}); delete one first"
            )

    def delete(self, base_id: str) -> None:
        """Remove uploaded base ``base_id`` (its folder goes at once, by one rename).

        Raises :class:`UnknownKnowledgeBaseError` (404) for an id that is not stored and
        :class:`ConflictError` (409) for a bundled base, which ships with the package.
        Procedures that used the base keep their results; a queued one fails when it runs.
        """
        if base_id in bundled_bases():
            raise ConflictError(
                f"knowledge base {base_id!r} is bundled with opsynth; only uploaded bases "
                "can be deleted"
            )
        path = self.resolve(base_id)  # <knowledge_dir>/<id>/base.yaml
        root = path.parent.parent
        trash = Path(tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}deleted-{base_id}-", dir=root))
        try:
            path.parent.rename(trash / base_id)
        except OSError:  # removed meanwhile by another request
            raise UnknownKnowledgeBaseError(f"unknown knowledge base {base_id!r}") from None
        finally:
            shutil.rmtree(trash, ignore_errors=True)
            with self._lock:
                self._cache.pop(path, None)
        logger.info("knowledge base %s deleted", base_id)

    def remove_stale_staging(self, older_than_s: float = STALE_STAGING_S) -> tuple[str, ...]:
        """Remove the staging (and deletion) folders that a crashed upload or delete left in
        :attr:`knowledge_dir`, those untouched for ``older_than_s`` seconds (a running upload
        of another process sharing the folder is younger); returns their names. The server
        calls it at start-up."""
        root = self.knowledge_dir
        if root is None or not root.is_dir():
            return ()
        now = time.time()
        removed: tuple[str, ...] = ()
        for p in sorted(root.iterdir()):
            if not p.name.startswith(STAGING_PREFIX) or not p.is_dir() or p.is_symlink():
                continue
            try:
                if now - p.stat().st_mtime < older_than_s:
                    continue
            except OSError:
                continue
            shutil.rmtree(p, ignore_errors=True)
            removed += (p.name,)
        if removed:
            logger.info("removed %d stale staging folder(s) in %s", len(removed), root)
        return removed


def _upload_issues(staging: Path) -> tuple[LintIssue, ...]:
    """Lint under the tag rule, plus: an upload must be paired with a known simulator."""
    base = staging / BASE_FILE
    try:
        issues = lint_source(staging)
    except KnowledgeError as exc:  # unreadable upload
        return exc.issues
    if not issues and paired_simulator(base) is None:
        known = ", ".join(available_plants())
        return (
            LintIssue(
                "not-paired",
                f"an uploaded base must name the simulator it is for (paired_simulator: "
                f"one of {known})",
                str(base),
            ),
        )
    return issues


def _stamp(folder: Path) -> tuple[int, ...]:
    """Modification times (ns) and sizes of a base's files: what the cache is keyed by."""
    files = sorted(p for p in folder.rglob("*") if p.suffix in (".yaml", ".md") and p.is_file())
    out: list[int] = []
    for p in files:
        st = p.stat()
        out += [st.st_mtime_ns, st.st_size]
    return tuple(out)


def _check_files(files: Mapping[str, str], limits: UploadLimits) -> dict[str, PurePosixPath]:
    """Relative .yaml/.md paths, sane names, no file standing where a folder must be, and
    the sizes within ``limits`` (files, UTF-8 bytes per file and per base)."""
    if len(files) > limits.files:
        raise TooLargeError(
            f"files: at most {limits.files} files per knowledge base "
            f"(OPSYNTH_MAX_UPLOAD_FILES); {len(files)} given"
        )
    rels = {name: _safe_relative(name) for name in files}
    folders = {str(parent) for r in rels.values() for parent in r.parents if str(parent) != "."}
    total = 0
    for name, rel in rels.items():
        if str(rel) in folders:
            raise InvalidUploadError(
                ("body", "files", name), "this path is both a file and a folder of another file"
            )
        text = files[name]
        if len(text) > limits.file_bytes:  # a UTF-8 byte per character at least
            size = len(text)
        else:
            try:
                size = len(text.encode("utf-8"))
            except UnicodeEncodeError:
                raise InvalidUploadError(
                    ("body", "files", name), "the text is not valid Unicode (lone surrogate)"
                ) from None
        if size > limits.file_bytes:
            raise TooLargeError(
                f"files[{quoted(name)}]: at most {limits.file_bytes} bytes per file "
                f"(OPSYNTH_MAX_UPLOAD_FILE_BYTES)"
            )
        total += size
        if total > limits.base_bytes:
            raise TooLargeError(
                f"files: at most {limits.base_bytes} bytes per knowledge base "
                f"(OPSYNTH_MAX_UPLOAD_BASE_BYTES)"
            )
    return rels


def _safe_relative(path: str) -> PurePosixPath:
    p = PurePosixPath(path)
    bad_part = any(
        not part
        or len(part.encode("utf-8", "replace")) > 255
        or "\x00" in part
        or part.startswith(".")
        for part in p.parts
    )
    if (
        bad_part
        or "\x00" in path
        or p.is_absolute()
        or ".." in p.parts
        or not p.parts
        or p.suffix not in (".yaml", ".md")
    ):
        raise InvalidUploadError(
            ("body", "files", path), "file paths must be relative .yaml or .md paths"
        )
    return p
