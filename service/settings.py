"""Service settings from environment variables with the prefix ``OPSYNTH_``."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator, model_validator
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

    # --- job liveness and retention (issue 13, items 3 and 4) -------------------------------
    lease_s: float = Field(
        60.0,
        gt=0,
        le=86400,
        description=(
            "seconds a running job's claim holds without a heartbeat; a job whose lease "
            "lapses is killed and requeued"
        ),
    )
    heartbeat_s: float = Field(
        5.0, gt=0, le=3600, description="seconds between a worker's heartbeats (below lease_s)"
    )
    max_attempts: int = Field(
        3,
        ge=1,
        le=100,
        description="attempts a job gets when its worker or server dies, before it is failed",
    )
    retention_days: float = Field(
        30.0,
        ge=0,
        le=36500,
        description=(
            "finished procedures older than this many days are deleted with their artifacts "
            "(by the server and `opsynth gc`); 0 keeps them forever"
        ),
    )
    gc_interval_s: float = Field(
        3600.0, gt=0, le=86400 * 7, description="seconds between the server's garbage collections"
    )

    @model_validator(mode="after")
    def _heartbeat_within_lease(self) -> Settings:
        if self.heartbeat_s >= self.lease_s:
            raise ValueError(
                f"heartbeat_s ({self.heartbeat_s}) must be below lease_s ({self.lease_s}): "
                "set OPSYNTH_HEARTBEAT_S lower or OPSYNTH_LEASE_S higher"
            )
        return self


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process's settings, read once; tests override by clearing the cache."""
    return Settings()
