"""Service settings from environment variables with the prefix ``OPSYNTH_``."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Settings of the service; every field can be set as ``OPSYNTH_<NAME>``."""

    model_config = SettingsConfigDict(env_prefix="OPSYNTH_", extra="ignore")

    data_dir: Path = Field(Path("./var"), description="database file and artifacts")
    database_url: str | None = Field(
        None, description="any SQLAlchemy URL; default: SQLite file opsynth.db in data_dir"
    )
    workers: int = Field(1, ge=1, le=64, description="training jobs at once")
    backend: Literal["local", "ray"] = Field(
        "local", description="where jobs run: local worker processes, or Ray tasks"
    )
    ray_address: str | None = Field(
        None, description="Ray cluster address for backend=ray; unset starts a local instance"
    )
    api_token: str | None = Field(None, description="when set, POST and DELETE need it")
    start_method: Literal["forkserver", "spawn"] = Field(
        "forkserver",
        description=(
            "how local worker processes start: forkserver imports the pipeline (torch, SB3) "
            "once and forks each job from it; spawn starts each job from a fresh interpreter"
        ),
    )

    # -- limits (issue #13): every input bounded; docs/service.md "Limits" lists them all ----
    max_body_bytes: int = Field(
        1_000_000, ge=1_000, le=1_000_000_000, description="bytes of a request body (413 above)"
    )
    max_upload_body_bytes: int = Field(
        12_000_000,
        ge=1_000,
        le=1_000_000_000,
        description="bytes of the body of POST /knowledge-bases (413 above)",
    )
    max_json_depth: int = Field(
        32, ge=4, le=200, description="nesting depth of a JSON body (422 deeper)"
    )
    max_upload_files: int = Field(64, ge=1, le=10_000, description="files per uploaded base")
    max_upload_file_bytes: int = Field(
        2_000_000, ge=1_000, le=1_000_000_000, description="UTF-8 bytes per uploaded file"
    )
    max_upload_base_bytes: int = Field(
        8_000_000, ge=1_000, le=10_000_000_000, description="UTF-8 bytes of an uploaded base"
    )
    max_uploaded_bases: int = Field(
        100, ge=0, le=100_000, description="uploaded knowledge bases stored at once"
    )
    # -- end of limits ------------------------------------------------------------------------

    @field_validator("api_token")
    @classmethod
    def _empty_token_is_none(cls, v: str | None) -> str | None:
        return v or None

    @property
    def artifacts_dir(self) -> Path:
        return self.data_dir / "artifacts"

    @property
    def knowledge_dir(self) -> Path:
        """Uploaded knowledge bases, one folder each (the bundled ones ship in the package)."""
        return self.data_dir / "knowledge-bases"

    @property
    def resolved_database_url(self) -> str:
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'opsynth.db').resolve()}"


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process's settings, read once; tests override by clearing the cache."""
    return Settings()
