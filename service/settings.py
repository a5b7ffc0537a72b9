"""Service settings from environment variables with the prefix ``OPSYNTH_``."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

# the names a browser on this machine uses for a service bound to loopback
LOOPBACK_HOSTS = ("localhost", "127.0.0.1", "::1")


class Settings(BaseSettings):
    """Settings of the service; every field can be set as ``OPSYNTH_<NAME>``."""

    model_config = SettingsConfigDict(env_prefix="OPSYNTH_", extra="ignore")

    data_dir: Path = Field(Path("./var"), description="database file and artifacts")
    database_url: str | None = Field(
        None, description="any SQLAlchemy URL; default: SQLite file opsynth.db in data_dir"
    )
    cache_dir: Path | None = Field(
        None,
        description="results jobs share (the oracle's values per exact problem), safe to "
        "delete; default: data_dir/cache",
    )
    workers: int = Field(1, ge=1, le=64, description="training jobs at once")
    backend: Literal["local", "ray"] = Field(
        "local", description="where jobs run: local worker processes, or Ray tasks"
    )
    ray_address: str | None = Field(
        None, description="Ray cluster address for backend=ray; unset starts a local instance"
    )
    api_token: SecretStr | None = Field(None, description="when set, POST and DELETE need it")
    api_tokens: dict[str, SecretStr] = Field(
        default_factory=dict,
        description=(
            'several tokens by name, as JSON (`{"ops": "...", "ci": "..."}`): any one '
            "is accepted, and the audit records its name (OPSYNTH_API_TOKEN is named default)"
        ),
    )
    allowed_hosts: list[str] = Field(
        default_factory=lambda: list(LOOPBACK_HOSTS),
        description=(
            "Host header values the service answers (as JSON: names, *.domain, or * for "
            "any); others get a 400. Default: the loopback names. `opsynth serve --host` "
            "adds the address it binds"
        ),
    )
    start_method: Literal["forkserver", "spawn"] = Field(
        "forkserver",
        description=(
            "how local worker processes start: forkserver imports the pipeline (torch, SB3) "
            "once and forks each job from it; spawn starts each job from a fresh interpreter"
        ),
    )

    shutdown_timeout_s: int = Field(
        5,
        ge=0,
        le=300,
        description=(
            "on SIGTERM, how long open connections (a browser following a run's event stream) "
            "may take to close before they are cut and the server stops"
        ),
    )
    log_format: Literal["json", "text"] = Field(
        "json",
        description=(
            "the server's and the workers' log records: one JSON object per line (default), "
            "or one readable line each"
        ),
    )
    log_level: Literal["debug", "info", "warning", "error"] = Field(
        "info", description="the lowest level logged (opsynth serve --log-level overrides it)"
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
    max_event_streams: int = Field(
        64,
        ge=1,
        le=10_000,
        description=(
            "event streams (GET /procedures/{id}/events) open at once; one more is a 503 with "
            "Retry-After"
        ),
    )
    # -- end of limits ------------------------------------------------------------------------
    event_keepalive_s: float = Field(
        15.0,
        ge=0.1,
        le=15.0,
        description=(
            "seconds an event stream may be quiet before it sends a keep-alive comment "
            "(`: ping`), so that proxies keep it open; at most 15 s, FastAPI's own interval"
        ),
    )
    # -- planner (issue #13 item 2): planning runs in a child process under these ------------
    planner_deadline_s: float = Field(
        60.0,
        gt=0,
        le=3600,
        description=(
            "cap on a knowledge base's planner.timeout_s: one deadline for a whole planning "
            "call (grounding, solving, the unsat-core loop), at which its process is killed"
        ),
    )
    planner_memory_mb: int = Field(
        1024,
        ge=16,
        le=1_048_576,
        description=(
            "MB of address space (RLIMIT_AS) a planning call's process may add to what it "
            "starts with"
        ),
    )
    max_planner_processes: int = Field(
        2,
        ge=1,
        le=256,
        description=(
            "planner processes the API server runs at once for why-not (each may take "
            "OPSYNTH_PLANNER_MEMORY_MB); one more request is a 503 with Retry-After"
        ),
    )
    # -- end of planner ----------------------------------------------------------------------

    @field_validator("api_token")
    @classmethod
    def _empty_token_is_none(cls, v: SecretStr | None) -> SecretStr | None:
        return v if v is not None and v.get_secret_value() else None

    @property
    def tokens(self) -> dict[str, str]:
        """Every accepted token by its name (empty: writes need none)."""
        out = {name: t.get_secret_value() for name, t in self.api_tokens.items()}
        if self.api_token is not None:
            out["default"] = self.api_token.get_secret_value()
        return out

    @property
    def artifacts_dir(self) -> Path:
        return self.data_dir / "artifacts"

    @property
    def resolved_cache_dir(self) -> Path:
        return self.cache_dir if self.cache_dir is not None else self.data_dir / "cache"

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
    default_variant: Literal["short", "middle", "full"] = Field(
        "full",
        description="the procedure variant whose steps a result shows first, when a request "
        "names none (short: fewest actions within 95 % of the best reward)",
    )
    act_threshold: float = Field(
        0.02,
        ge=0,
        le=1,
        description="a target still inside its band is acted on when PID alone is forecast "
        "to lose more than this fraction of the objective's maximum over its horizon, when a "
        "request's act_threshold names none",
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
