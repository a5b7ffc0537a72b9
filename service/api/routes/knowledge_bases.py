"""The /knowledge-bases resource: bundled and uploaded plant knowledge bases."""

from __future__ import annotations

import dataclasses
import re
import shutil
import tempfile
from collections.abc import Mapping
from enum import Enum
from pathlib import Path, PurePosixPath
from typing import Any

from fastapi import APIRouter, HTTPException, status
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field

from opsynth.knowledge import KnowledgeBase, KnowledgeError, bundled_bases, lint_knowledge_base
from opsynth.service.api.deps import SettingsDep, TokenDep
from opsynth.service.jobs import PipelineError
from opsynth.service.pipeline import load_base, uploaded_bases
from opsynth.simulator.signals import SIGNALS_BY_TAG

router = APIRouter(tags=["knowledge bases"])

ID_PATTERN = re.compile(r"[a-z0-9][a-z0-9_-]{0,62}")  # used with fullmatch
MAX_FILES = 64
MAX_FILE_CHARS = 2_000_000


def jsonable(obj: Any) -> Any:
    """Frozen dataclasses, enums, tuples and mappings as JSON-safe data."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Enum):
        return obj.value
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | set | frozenset):
        return [jsonable(v) for v in obj]
    return obj


def kb_public(kb: KnowledgeBase) -> dict[str, Any]:
    docs = [
        {
            "id": d.id,
            "title": d.title,
            "sections": [
                {"anchor": s.anchor, "title": s.title, "level": s.level, "text": s.text}
                for s in d.sections.values()
            ],
        }
        for d in kb.documents
    ]
    body = {
        k: jsonable(getattr(kb, k))
        for k in (
            "name",
            "title",
            "version",
            "description",
            "paired_simulator",
            "elements",
            "quantities",
            "tags",
            "controllers",
            "manipulables",
            "rules",
            "malfunctions",
        )
    }
    body["documents"] = docs
    return body


class KnowledgeBaseSummary(BaseModel):
    id: str
    title: str
    version: str
    origin: str = Field(description="bundled | uploaded")
    rules: int


class KnowledgeBaseCreate(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {
                    "id": "tank-demo",
                    "files": {"base.yaml": "format_version: 1\n...", "docs/manual.md": "# ..."},
                }
            ]
        },
    )

    id: str = Field(description="lower-case id: letters, digits, - and _")
    files: dict[str, str] = Field(
        description="the base's files by relative path: base.yaml and its Markdown documents"
    )


def _summaries(knowledge_dir: Path) -> list[KnowledgeBaseSummary]:
    out = []
    for origin, names in (
        ("bundled", bundled_bases()),
        ("uploaded", uploaded_bases(knowledge_dir)),
    ):
        for name in names:
            try:
                kb = load_base(name, knowledge_dir)
            except PipelineError:
                continue
            out.append(
                KnowledgeBaseSummary(
                    id=name, title=kb.title, version=kb.version, origin=origin, rules=len(kb.rules)
                )
            )
    return out


@router.get("/knowledge-bases", response_model=list[KnowledgeBaseSummary])
def list_knowledge_bases(settings: SettingsDep) -> list[KnowledgeBaseSummary]:
    return _summaries(settings.knowledge_dir)


@router.get("/knowledge-bases/{kb_id}", summary="Elements, rules (with citations), documents")
def get_knowledge_base(kb_id: str, settings: SettingsDep) -> dict[str, Any]:
    try:  # one load: an unknown id and a base that no longer loads are both not there
        kb = load_base(kb_id, settings.knowledge_dir)
    except PipelineError as exc:
        raise HTTPException(404, str(exc)) from exc
    return kb_public(kb)


def _bad_file(path: str, msg: str) -> HTTPException:
    return HTTPException(422, [{"loc": ["body", "files", path], "type": "value_error", "msg": msg}])


def _check_files(files: dict[str, str]) -> dict[str, PurePosixPath]:
    """Relative .yaml/.md paths, sane names, no file standing where a folder must be."""
    if len(files) > MAX_FILES:
        raise HTTPException(
            422,
            [
                {
                    "loc": ["body", "files"],
                    "type": "value_error",
                    "msg": f"at most {MAX_FILES} files",
                }
            ],
        )
    rels = {name: _safe_relative(name) for name in files}
    folders = {str(parent) for r in rels.values() for parent in r.parents if str(parent) != "."}
    for name, rel in rels.items():
        if str(rel) in folders:
            raise _bad_file(name, "this path is both a file and a folder of another file")
        text = files[name]
        if len(text) > MAX_FILE_CHARS:
            raise _bad_file(name, f"files must be at most {MAX_FILE_CHARS} characters")
        try:
            text.encode("utf-8")
        except UnicodeEncodeError:
            raise _bad_file(name, "the text is not valid Unicode (lone surrogate)") from None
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
        raise HTTPException(
            422,
            [
                {
                    "loc": ["body", "files", path],
                    "type": "value_error",
                    "msg": "file paths must be relative .yaml or .md paths",
                }
            ],
        )
    return p


@router.post(
    "/knowledge-bases",
    status_code=status.HTTP_201_CREATED,
    dependencies=[TokenDep],
    summary="Upload a knowledge base; lint problems come back as 422 with file, line, message",
    response_model=None,
)
def upload_knowledge_base(body: KnowledgeBaseCreate, settings: SettingsDep) -> JSONResponse:
    if not ID_PATTERN.fullmatch(body.id):
        raise HTTPException(
            422,
            [
                {
                    "loc": ["body", "id"],
                    "type": "value_error",
                    "msg": "id must be lower-case letters, digits, - and _",
                }
            ],
        )
    if body.id in bundled_bases() or body.id in uploaded_bases(settings.knowledge_dir):
        raise HTTPException(
            409,
            f"knowledge base {body.id!r} exists already; choose a new id "
            "(stored bases are never overwritten)",
        )
    if "base.yaml" not in body.files:
        raise HTTPException(
            422,
            [
                {
                    "loc": ["body", "files"],
                    "type": "value_error",
                    "msg": "files must contain base.yaml",
                }
            ],
        )
    rels = _check_files(body.files)
    settings.knowledge_dir.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{body.id}-", dir=settings.knowledge_dir))
    try:
        for name, text in body.files.items():
            target = staging / rels[name]
            try:
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_text(text, encoding="utf-8")
            except OSError as exc:
                raise _bad_file(name, f"cannot store this file: {exc.strerror or exc}") from None
        issues = lint_knowledge_base(staging, known_tags=SIGNALS_BY_TAG)
        if issues:
            root = str(staging) + "/"
            problems = [
                {
                    "file": i.file.replace(root, ""),
                    "line": i.line,
                    "code": i.code,
                    "message": i.message,
                }
                for i in issues
            ]
            return JSONResponse(status_code=422, content={"detail": problems})
        final = settings.knowledge_dir / body.id
        try:
            staging.rename(final)
        except OSError:  # another upload of the same id won the race
            raise HTTPException(
                409, f"knowledge base {body.id!r} exists already; choose a new id"
            ) from None
    except KnowledgeError as exc:  # unreadable upload
        return JSONResponse(
            status_code=422,
            content={
                "detail": [
                    {"file": i.file, "line": i.line, "code": i.code, "message": i.message}
                    for i in exc.issues
                ]
            },
        )
    finally:
        if staging.exists():
            shutil.rmtree(staging, ignore_errors=True)
    kb = load_base(body.id, settings.knowledge_dir)
    return JSONResponse(
        status_code=201,
        content=KnowledgeBaseSummary(
            id=body.id, title=kb.title, version=kb.version, origin="uploaded", rules=len(kb.rules)
        ).model_dump(),
        headers={"Location": f"/knowledge-bases/{body.id}"},
    )
