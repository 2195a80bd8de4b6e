"""The service's settings: :class:`Settings`, read from ``GRASP_PLANNER_<NAME>`` environment
variables by pydantic-settings (the ranges are its fields' constraints) when the app is created;
:func:`settings_table` is the README's table of them."""

from __future__ import annotations

import json
import os
from typing import Any

from pydantic import Field, ValidationError, ValidationInfo, field_validator, model_validator
from pydantic_core import PydanticUseDefault
from pydantic_settings import BaseSettings, SettingsConfigDict

from planner.batch.design import MAX_EVALUATIONS as DESIGN_MAX_EVALUATIONS
from planner.batch.sweep import MAX_POINTS as SWEEP_MAX_POINTS
from planner.check.verify import DEFAULT_WORK as DEFAULT_VERIFY_WORK
from planner.model.schema import MAX_TIME_LIMIT_S
from planner.solve.catalog import MAX_PHALANGES as CATALOG_MAX_K

#: the prefix of every setting's environment variable
ENV_PREFIX = "GRASP_PLANNER_"
#: the name of the single GRASP_PLANNER_TOKEN among named tokens (and of jobs stored before owners)
DEFAULT_NAME = "default"
#: settings whose values are secrets: never echoed in an error
SECRETS = ("token", "tokens")
#: longest token name
MAX_NAME = 64
#: where the job store lives unless GRASP_PLANNER_DATA_DIR says otherwise
DEFAULT_DATA_DIR = os.path.join(os.environ.get("XDG_DATA_HOME") or os.path.join("~", ".local", "share"),
                                "grasp-planner")


class Settings(BaseSettings):
    """The service's settings: ``GRASP_PLANNER_<NAME>`` environment variables (an empty or blank
    one is unset); :meth:`from_env` names the variable of a bad value."""

    model_config = SettingsConfigDict(env_prefix=ENV_PREFIX, frozen=True, extra="ignore", env_ignore_empty=True)

    token: str | None = Field(default=None, description="when set (non-empty), every `/v1` endpoint needs "
                                                        "`Authorization: Bearer <token>`; its name is `default`")
    tokens: str | None = Field(default=None, description="named tokens, a JSON object `{\"name\": \"token\", ...}`: "
                               "each job belongs to the name that submitted it and is invisible to the others")
    allowed_hosts: str = Field(default="localhost,127.0.0.1", min_length=1,
                               description="comma-separated `Host` names served (others get 400; `*` any): "
                                           "add the name clients use, e.g. the service's DNS name")
    workers: int = Field(default=2, ge=1, le=64, description="solver worker processes (per uvicorn process: "
                                                              "`serve --workers N` multiplies it)")
    queue: int = Field(default=4, ge=0, le=1024, description="requests that may wait for a worker; the next gets 503")
    light_workers: int = Field(default=1, ge=1, le=64, description="processes of the light lane: plans whose "
                               "estimated cost is at most `LIGHT_MAX_COST` (docs/lanes.md); "
                               "`WORKERS` is the heavy lane")
    light_max_cost: int = Field(default=200, ge=0, le=10**9,
                                description="a plan's estimated cost (phalanges x a factor per option, docs/lanes.md) "
                                            "up to which it takes the light lane")
    light_time_cap: float = Field(default=2.0, ge=0.1, le=MAX_TIME_LIMIT_S,
                                  description="seconds a plan may spend in the light lane (waiting included); then "
                                              "it is restarted in the heavy lane, within its own time limit")
    heavy_queue: int = Field(default=2, ge=0, le=1024, description="plans that may wait for a heavy lane worker; "
                             "the next gets 503 + Retry-After")
    max_time_limit: float = Field(default=60.0, ge=0.1, le=MAX_TIME_LIMIT_S,
                                  description="seconds; a request's `time_limit` is capped to it (waiting counts)")
    max_body: int = Field(default=256 * 1024, ge=1024, le=64 * 1024 * 1024,
                          description="bytes; larger bodies get 413")
    analysis_workers: int = Field(default=1, ge=1, le=64, description="processes for verify, render, kinematics "
                                  "and the theory endpoints (apart from the solver workers: they cannot hold up "
                                  "`/v1/plan`)")
    analysis_time_limit: float = Field(default=10.0, ge=0.5, le=MAX_TIME_LIMIT_S,
                                       description="seconds a verify, render, kinematics or theory request may take "
                                                   "(waiting included); then 503")
    max_analysis_work: int = Field(default=DEFAULT_VERIFY_WORK, ge=1000, le=10**9,
                                   description="segment pairs a verify or render request may check, estimated from "
                                               "the hand: per grasp K (K - 1) / 2 per finger, K_a K_b per two "
                                               "coplanar fingers, 200 per phalanx meeting a circle or ellipse (50 "
                                               "a polygon) for its contact check (422 beyond; the default admits "
                                               "every request the schema allows)")
    request_timeout: float = Field(default=30.0, ge=1.0, le=3600.0,
                                   description="seconds a client has to send a whole request, headers and body; "
                                               "then the connection is closed")
    header_timeout: float = Field(default=5.0, ge=0.5, le=3600.0,
                                  description="seconds a connection has to send a whole request head (request line "
                                              "and headers) once it opened or sent a first byte; then it is closed")
    keep_alive: float = Field(default=5.0, ge=0.5, le=600.0,
                              description="seconds an idle keep-alive connection is kept open")
    max_connections: int = Field(default=512, ge=8, le=100_000,
                                 description="requests being answered at once per process (an idle or "
                                             "half-sent connection does not count); beyond, a JSON 503 + Retry-After")
    data_dir: str = Field(default=DEFAULT_DATA_DIR, min_length=1,
                          description="directory of the job database (`jobs.sqlite3`) and cancellation flags")
    database_url: str | None = Field(default=None, description="SQLAlchemy URL of the job store, e.g. "
                                     "`postgresql+psycopg://user:pw@host/db`; unset: SQLite in the data directory")
    job_workers: int = Field(default=2, ge=1, le=64, description="processes that run jobs' tasks (separate from "
                             "`WORKERS`: a sweep cannot starve `/v1/plan`)")
    running_jobs: int = Field(default=1, ge=1, le=64, description="jobs that run at once; the others wait, queued")
    max_queued_jobs: int = Field(default=16, ge=1, le=10000,
                                 description="queued jobs at most; the next submission gets 503 + Retry-After")
    max_sweep_points: int = Field(default=100_000, ge=1, le=SWEEP_MAX_POINTS,
                                  description="grid points a sweep job may have (422 beyond)")
    max_job_seconds: float = Field(default=100_000.0, ge=1.0, le=10**9,
                                   description="a job's budget, its estimated solve time (422 beyond): a plan's, "
                                               "a sweep's or a design's plans x their time limit, a catalog's "
                                               "tasks and configurations x their measured cost (docs/contract.md)")
    job_memory_mb: int = Field(default=512, ge=16, le=1 << 24,
                               description="MiB of address space a job worker may add to its start; a task past "
                                           "it fails its job (`out of memory`), the worker lives on; a catalog "
                                           "whose largest task is estimated past it is refused (422); not on Dask")
    max_queued_per_owner: int = Field(default=8, ge=1, le=10000,
                                      description="queued jobs of one token name at most (with tokens), so that "
                                                  "one name cannot fill the queue; the next gets 503 + Retry-After")
    max_running_per_owner: int = Field(default=2, ge=1, le=1024,
                                       description="jobs of one token name (or, without tokens, of everyone) that "
                                                   "run at once across the processes on the store; the others wait")
    max_design_evaluations: int = Field(default=20_000, ge=1, le=DESIGN_MAX_EVALUATIONS,
                                        description="designs x targets of a design job (422 beyond)")
    max_catalog_k: int = Field(default=12, ge=1, le=CATALOG_MAX_K,
                               description="largest K of a catalog job (422 beyond)")
    job_ttl: float = Field(default=7 * 24 * 3600.0, ge=0.0, le=10 * 365 * 24 * 3600.0,
                           description="seconds a finished job and its results are kept; 0: until deleted")
    job_stale_after: float = Field(default=30.0, ge=2.0, le=3600.0,
                                   description="seconds without a heartbeat after which a running job's process is "
                                               "taken for dead and the job queued again (resumed)")
    instance_id: str | None = Field(default=None, max_length=64, pattern=r"^[A-Za-z0-9._-]+$",
                                    description="a lasting id of this service process (letters, digits, `._-`): a "
                                                "restart with the same id takes its running jobs back at once; unset: "
                                                "the host, the data directory and a slot of it")
    dask_scheduler: str | None = Field(default=None, description="address of a Dask scheduler "
                                       "(`tcp://host:8786`): jobs' tasks run on that cluster instead")

    @field_validator("*", mode="before")
    @classmethod
    def _blank_is_unset(cls, value: Any, info: ValidationInfo) -> Any:
        if isinstance(value, str) and not value.strip():
            if value and info.field_name in SECRETS:  # "  " as a token would silently turn auth off
                raise ValueError("is blank: leave it empty (or unset) for no authentication")
            raise PydanticUseDefault()
        return value

    @field_validator("token")
    @classmethod
    def _no_blanks(cls, value: str | None) -> str | None:
        if value is not None and value != value.strip():
            raise ValueError("must not start or end with blanks (a client's token never would)")
        return value

    @field_validator("tokens")
    @classmethod
    def _named_tokens(cls, value: str | None) -> str | None:
        if value is None:
            return None
        try:
            named = json.loads(value)
        except ValueError:
            raise ValueError('must be a JSON object {"name": "token", ...}') from None
        if not isinstance(named, dict) or not named:
            raise ValueError('must be a non-empty JSON object {"name": "token", ...}')
        for name, token in named.items():
            if not (0 < len(name) <= MAX_NAME) or not name.isprintable():
                raise ValueError(f"name {name[:MAX_NAME]!r}: 1 to {MAX_NAME} printable characters")
            if not isinstance(token, str) or not token.strip() or token != token.strip():
                raise ValueError(f"the token of {name!r} must be a non-empty string without surrounding blanks")
        if len(set(named.values())) != len(named):
            raise ValueError("two names have the same token")
        return value

    @model_validator(mode="after")
    def _one_owner_per_token(self) -> Settings:
        names = json.loads(self.tokens) if self.tokens else {}
        if self.token is not None and (DEFAULT_NAME in names or self.token in names.values()):
            raise ValueError(f"GRASP_PLANNER_TOKEN is the name {DEFAULT_NAME!r}: that name or its token is in "
                             "GRASP_PLANNER_TOKENS as well")
        return self

    @property
    def principals(self) -> dict[str, str] | None:
        """``{name: token}`` of every accepted token (``GRASP_PLANNER_TOKEN`` as ``default``); None
        when no token is set (local use: no authentication, no owners)."""
        named = dict(json.loads(self.tokens)) if self.tokens else {}
        if self.token is not None:
            named[DEFAULT_NAME] = self.token
        return named or None

    @property
    def hosts(self) -> list[str]:
        """The ``Host`` names served (``["*"]``: any)."""
        return [h.strip() for h in self.allowed_hosts.split(",") if h.strip()] or ["*"]

    @classmethod
    def from_env(cls) -> Settings:
        """The settings of this process's environment; a bad value raises ValueError naming the
        variable and the rule (``GRASP_PLANNER_WORKERS=2.7`` is refused, not truncated)."""
        try:
            return cls()
        except ValidationError as err:
            e = err.errors()[0]
            name = str(e["loc"][0]) if e["loc"] else "tokens"
            # a token's value is never printed (the message goes to logs)
            got = "" if name in SECRETS or not e["loc"] else f" (got {e.get('input')!r})"
            raise ValueError(f"{env_var(name)}: {e['msg'].removeprefix('Value error, ')}{got}") from None


def env_var(name: str) -> str:
    """The environment variable of the setting ``name``."""
    return f"{ENV_PREFIX}{name.upper()}"


def settings_table() -> str:
    """The README's settings table, from the class (its defaults, ranges and descriptions)."""
    rows = ["| environment variable | default (range) | meaning |", "|---|---|---|"]
    for name, field in Settings.model_fields.items():
        lo = next((m.ge for m in field.metadata if getattr(m, "ge", None) is not None), None)
        hi = next((m.le for m in field.metadata if getattr(m, "le", None) is not None), None)
        def num(v: float) -> str:
            return str(v) if isinstance(v, int) else f"{v:g}"

        default = "unset" if field.default is None else f"`{field.default}`" if isinstance(field.default, str) \
            else num(field.default)
        rng = f" ({num(lo)}..{num(hi)})" if lo is not None and hi is not None else ""
        rows.append(f"| `{env_var(name)}` | {default}{rng} | {field.description} |")
    return "\n".join(rows)
