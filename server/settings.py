"""Server configuration, read from the environment with the prefix ``ADAPTLAB_``.

Every field can be set as ``ADAPTLAB_<FIELD>`` (e.g. ``ADAPTLAB_FRAME_HZ=60``) or passed
to :class:`Settings` directly; nothing here is created at import time, so tests build
their own ``Settings(...)`` and hand it to :func:`adaptlab.server.app.create_app`.

The validators refuse values that would let one browser hurt the others (huge messages,
unbounded speeds, frame rates the scheduler cannot meet) or that point the static file
routes at something that is not a directory.
"""

from __future__ import annotations

import ipaddress
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

REPO_ROOT = Path(__file__).resolve().parents[1]
"""The directory holding ``server/``, ``static/``, ``lessons/`` and ``node_modules/``: the
checkout (``adaptlab/server`` links to its ``server/``), or the installed package
``site-packages/adaptlab``, where the wheel puts the lessons, the pages and the browser
libraries (setup.py copies them in at build time)."""

BUNDLED_LESSONS = REPO_ROOT / "lessons"
"""The lessons that come with the lab (``adaptlab lessons init DIR`` copies them)."""


def _installed_meshcat_dist() -> Path:
    """The ``viewer/dist`` directory of the installed ``meshcat`` Python package.

    The viewer bundle is served from there, never copied into the repository.
    """
    import meshcat  # imported lazily: only the path is needed

    return Path(meshcat.__file__).resolve().parent / "viewer" / "dist"


class Settings(BaseSettings):
    """Everything the server can be told; SI units (seconds, hertz, bytes)."""

    model_config = SettingsConfigDict(env_prefix="ADAPTLAB_", extra="forbid")

    host: str = Field("127.0.0.1", description="Interface to bind; 0.0.0.0 for a classroom.")
    port: int = Field(8000, ge=1, le=65535, description="TCP port for pages, API and websocket.")

    lessons_dir: Path = Field(BUNDLED_LESSONS, description="Directory of lesson *.yaml.")
    schema_file: Path | None = Field(
        None, description="Lesson JSON Schema; default <lessons_dir>/lesson.schema.json."
    )
    static_dir: Path = Field(REPO_ROOT / "static", description="Lesson pages (HTML, CSS, JS).")
    node_modules_dir: Path = Field(
        REPO_ROOT / "node_modules",
        description="npm install of package.json (uPlot, KaTeX, marked).",
    )
    meshcat_dist_dir: Path | None = Field(
        None, description="meshcat viewer bundle; default: the installed meshcat package."
    )

    frame_hz: float = Field(30.0, description="Scheduler tick and frame rate [Hz].")
    plot_hz: float = Field(100.0, description="Plot samples per simulated second [Hz].")
    max_catchup_s: float = Field(
        0.1,
        description="Largest wall-clock gap [s] one tick makes up for; a longer stall is "
        "dropped so a busy server slows the simulation down instead of bursting.",
    )
    min_speed: float = Field(0.25, description="Slowest allowed playback speed [x real time].")
    max_speed: float = Field(10.0, description="Fastest allowed playback speed [x real time].")
    start_playing: bool = Field(
        True, description="A new session plays at once (False: waits for 'play')."
    )

    max_sessions: int = Field(200, ge=1, le=10_000, description="Concurrent websocket sessions.")
    capacity: float = Field(
        74.0, gt=0, le=100_000,
        description="Student equivalents one server process admits (server/capacity.py: 1 "
        "SE = one paper-000 session, 12 ms of CPU per second; 74 SE = 0.9 of a core). A "
        "student past it, or past the tick budget, is told the lab is full; the others keep "
        "real time.",
    )  # fmt: skip
    admission: bool = Field(
        True, description="Turn newcomers away when the lab is full (capacity). False: admit "
        "up to max_sessions whatever the load, and every session slows down together (a "
        "test of other limits, a benchmark of overload).",
    )  # fmt: skip
    max_sessions_per_client: int = Field(
        6,
        ge=0,
        le=10_000,
        description="Sessions one client address may have open at once (0: no limit). A "
        "classroom behind one NAT address needs 0 or a class-sized number.",
    )
    max_client_messages_per_second: int = Field(
        200,
        ge=1,
        le=100_000,
        description="Messages per second one client address may send over all its sessions.",
    )
    max_resets_per_second: float = Field(
        2.0,
        gt=0,
        le=50,
        description="Resets per second one session may ask for (a reset rebuilds the scene).",
    )
    max_send_stall_s: float = Field(
        20.0,
        ge=1,
        le=600,
        description="A client whose socket has not taken one message for this long [s] "
        "does not read: it is closed.",
    )
    max_queued_messages: int = Field(
        200,
        ge=10,
        le=100_000,
        description="Messages other than frames, scenes, acks and errors (which are merged "
        "or capped) one client may leave unread before it is closed.",
    )
    trusted_proxies: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="Comma-separated addresses of reverse proxies whose X-Forwarded-For "
        "names the real client; without one, the peer address is the client.",
    )
    max_message_bytes: int = Field(4096, description="Largest accepted client message [bytes].")
    max_messages_per_second: int = Field(50, description="Client messages per session per second.")
    max_pending_samples_s: float = Field(
        10.0,
        description="Plot samples [simulated s] kept for a client that cannot keep up; older "
        "samples are dropped first.",
    )
    tick_budget: float = Field(
        0.6,
        description="Share of each frame period a sim worker may spend stepping; beyond it "
        "every session on that worker slows down by the same factor (frames stay on time).",
    )
    sim_threads: int = Field(
        0,
        ge=0,
        le=64,
        description="Threads stepping simulations (a session always stays on one thread); "
        "0 steps on the event loop. Threads only help if the compiled core releases the GIL.",
    )
    workers: int = Field(
        1,
        ge=1,
        le=64,
        description="Server processes sharing the port (sessions are independent, so a "
        "class spreads over the cores); each has its own scheduler.",
    )

    max_run_duration_s: float = Field(120.0, description="Longest headless run [s].")
    download_max_rows: int = Field(
        200_000,
        ge=1,
        le=10_000_000,
        description="Most rows (duration x sample rate, at most one per step) one download "
        "may hold; beyond, 413 saying how to ask for less.",
    )
    download_running: int = Field(
        1,
        ge=1,
        le=16,
        description="Downloads run at once per server process, each in its own worker "
        "process at nice 10 (out of the live sessions' share).",
    )
    download_waiting: int = Field(
        2,
        ge=0,
        le=100,
        description="Downloads that may wait for a running one (per process); beyond, 429 "
        "with Retry-After.",
    )
    download_time_limit_s: float = Field(
        60.0,
        gt=0,
        le=3600,
        description="Wall time one download's run (and each later piece of its text) may "
        "take in its worker; beyond, 503 and the worker is replaced.",
    )
    download_stream_limit_s: float = Field(
        600.0,
        ge=1,
        le=86400,
        description="Wall time a download's response may take to send; a client still "
        "reading after this is cut off.",
    )
    run_sample_hz: float = Field(1000.0, description="Default sample rate of a download [Hz].")
    max_stored_runs: int = Field(
        5000, ge=1, le=10_000_000,
        description="Run files kept in <data_dir>/runs (Save run, restart survival); the "
        "oldest are dropped beyond.",
    )  # fmt: skip
    max_stored_run_bytes: int = Field(
        500 * 1024 * 1024, ge=1024, le=1 << 40,
        description="Bytes the stored run files may take (a run file is 10-30 kB); the "
        "oldest are dropped beyond.",
    )  # fmt: skip
    runs_per_minute: int = Field(
        30, ge=1, le=10_000,
        description="Run files one client address may store per minute; beyond, 429.",
    )  # fmt: skip

    autostart_scheduler: bool = Field(
        True,
        description="Tick in real time. False: nothing steps until a test calls "
        "app.state.hub.tick() (deterministic tests).",
    )
    ws_deflate: bool = Field(
        False,
        description="permessage-deflate on the websocket. Off: it cost ~25% of the server's "
        "CPU per frame under load (bench/load.py), and a frame is only ~3.5 kB "
        "(~100 kB/s per student). Turn on for a slow classroom network.",
    )
    ws_impl: Literal["auto", "websockets", "websockets-sansio", "wsproto"] = Field(
        "auto", description="uvicorn's websocket implementation."
    )
    warm_up: bool = Field(
        True, description="At start-up, run every lesson a few steps to load the compiled core."
    )
    warm_up_in_background: bool = Field(
        True,
        description="Answer HTTP while the warm-up compiles (a first start: about a minute; "
        "lesson pages say 'preparing' until their system is ready). False: serve only once "
        "every system is loaded.",
    )
    gzip_min_bytes: int = Field(1000, ge=0, description="HTTP responses above this are gzipped.")

    api_docs: bool = Field(
        False,
        description="Serve the OpenAPI description at /openapi.json (never the Swagger or "
        "ReDoc pages: they load from a CDN, and classrooms are offline).",
    )
    allowed_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="Comma-separated page origins (http://host:port or host:port) whose "
        "pages may open a lesson websocket besides the server's own Host, e.g. behind a "
        "reverse proxy that rewrites Host. Compared without the scheme.",
    )

    data_dir: Path = Field(
        Path("~/.local/share/adaptlab"),
        description="Where the lab keeps what it must not lose: the SQLite database of "
        "students and attempts, and the key that signs their cookies (created on first "
        "start; the Docker image keeps it on a volume).",
    )
    database_url: str | None = Field(
        None,
        description="SQLAlchemy URL of the classroom database, e.g. "
        "postgresql+psycopg://lab@db/lab; default: sqlite:///<data_dir>/adaptlab.sqlite3.",
    )
    secret_key: SecretStr | None = Field(
        None,
        description="The key that signs the student cookies (at least 32 characters, e.g. "
        "`openssl rand -hex 32`). Replicas behind one load balancer must share it, or a "
        "student who reaches another replica is signed out; default: <data_dir>/secret.key, "
        "made on first start (one key per data directory).",
    )
    instructor_token: str | None = Field(
        None,
        min_length=16,
        description="Token of the instructor's endpoints (the gradebook) and of the studio "
        "(adaptlab studio); default: a new random one at every start, printed with the "
        "instructor's URL.",
    )
    studio_token_failures_per_minute: int = Field(
        10,
        ge=1,
        le=1000,
        description="Wrong instructor tokens the studio accepts per minute (the URL and every "
        "client's token field together); beyond, every unlock is refused until the minute is "
        "over. Requests made by another site's page are not counted.",
    )
    studio_max_file_name_chars: int = Field(
        100,
        ge=8,
        le=255,
        description="Longest file name 'Save lesson' accepts (a bare *.yaml name, written "
        "inside the lessons directory).",
    )

    @field_validator("host")
    @classmethod
    def _host_is_an_address(cls, value: str) -> str:
        # A hostname such as "localhost" is fine; an empty string or a URL is a mistake
        # that uvicorn would otherwise interpret in surprising ways.
        if value == "localhost":
            return value
        try:
            ipaddress.ip_address(value)
        except ValueError as exc:
            raise ValueError(f"host must be an IP address or 'localhost', not {value!r}") from exc
        return value

    @field_validator("secret_key")
    @classmethod
    def _long_enough_key(cls, value: SecretStr | None) -> SecretStr | None:
        # Anyone holding one cookie can search for a short key offline, then sign any id.
        if value is not None and len(value.get_secret_value().encode()) < 32:
            raise ValueError("secret_key must be at least 32 characters (openssl rand -hex 32)")
        return value

    @field_validator("trusted_proxies", mode="before")
    @classmethod
    def _proxies(cls, value: object) -> object:
        if isinstance(value, str):
            value = [part.strip() for part in value.split(",") if part.strip()]
        return value

    @field_validator("trusted_proxies")
    @classmethod
    def _proxies_are_addresses(cls, value: list[str]) -> list[str]:
        for entry in value:
            try:
                ipaddress.ip_address(entry)
            except ValueError as exc:
                raise ValueError(f"trusted_proxies: {entry!r} is not an IP address") from exc
        return value

    @field_validator("allowed_origins", mode="before")
    @classmethod
    def _origins(cls, value: object) -> object:
        # From the environment: "http://lab.school:80,10.0.0.5:8000" (no JSON list).
        if isinstance(value, str):
            value = [part.strip() for part in value.split(",") if part.strip()]
        return value

    @field_validator("allowed_origins")
    @classmethod
    def _origins_are_origins(cls, value: list[str]) -> list[str]:
        for entry in value:
            rest = entry.split("://", 1)[-1].rstrip("/")
            if not rest or any(c in rest for c in "/?#@ "):
                raise ValueError(
                    f"allowed_origins: {entry!r} is not an origin (http://host:port or host:port)"
                )
        return value

    @field_validator("frame_hz")
    @classmethod
    def _frame_rate(cls, value: float) -> float:
        if not 1.0 <= value <= 120.0:
            raise ValueError(f"frame_hz must be within 1..120 Hz, not {value}")
        return value

    @field_validator("plot_hz")
    @classmethod
    def _plot_rate(cls, value: float) -> float:
        if not 1.0 <= value <= 2000.0:
            raise ValueError(f"plot_hz must be within 1..2000 Hz, not {value}")
        return value

    @field_validator("max_catchup_s")
    @classmethod
    def _catchup(cls, value: float) -> float:
        if not 0.0 < value <= 1.0:
            raise ValueError(f"max_catchup_s must be within (0, 1] s, not {value}")
        return value

    @field_validator("tick_budget")
    @classmethod
    def _budget(cls, value: float) -> float:
        # Above ~0.9 the worker has no slack left for commands and the frames go late.
        if not 0.05 <= value <= 0.9:
            raise ValueError(f"tick_budget must be within 0.05..0.9, not {value}")
        return value

    @field_validator("max_message_bytes")
    @classmethod
    def _message_size(cls, value: int) -> int:
        # The protocol's largest legitimate message is a 'set' of a few dozen bytes;
        # a larger limit only gives a flood more to parse.
        if not 256 <= value <= 65536:
            raise ValueError(f"max_message_bytes must be within 256..65536, not {value}")
        return value

    @field_validator("max_messages_per_second")
    @classmethod
    def _message_rate(cls, value: int) -> int:
        if not 1 <= value <= 1000:
            raise ValueError(f"max_messages_per_second must be within 1..1000, not {value}")
        return value

    @field_validator("max_pending_samples_s")
    @classmethod
    def _pending(cls, value: float) -> float:
        if not 0.1 <= value <= 120.0:
            raise ValueError(f"max_pending_samples_s must be within 0.1..120 s, not {value}")
        return value

    @field_validator("max_run_duration_s")
    @classmethod
    def _run_duration(cls, value: float) -> float:
        if not 0.0 < value <= 3600.0:
            raise ValueError(f"max_run_duration_s must be within (0, 3600] s, not {value}")
        return value

    @field_validator("run_sample_hz")
    @classmethod
    def _run_rate(cls, value: float) -> float:
        if not 1.0 <= value <= 1e6:
            raise ValueError(f"run_sample_hz must be within 1..1e6 Hz, not {value}")
        return value

    @field_validator("lessons_dir", "static_dir")
    @classmethod
    def _existing_directory(cls, value: Path) -> Path:
        value = value.expanduser().resolve()
        if not value.is_dir():
            raise ValueError(f"{value} is not a directory")
        return value

    @field_validator("data_dir")
    @classmethod
    def _data_dir(cls, value: Path) -> Path:
        value = value.expanduser().resolve()
        if value.exists() and not value.is_dir():
            raise ValueError(f"data_dir {value} exists and is not a directory")
        return value

    @field_validator("node_modules_dir", "meshcat_dist_dir")
    @classmethod
    def _resolved(cls, value: Path | None) -> Path | None:
        # Not required to exist: without `npm ci` the pages load but the /vendor/ routes
        # answer 404, which the catalogue page reports; the server itself still runs.
        return None if value is None else value.expanduser().resolve()

    @model_validator(mode="after")
    def _consistent(self) -> Settings:
        if not 0.0 < self.min_speed <= 1.0 <= self.max_speed <= 100.0:
            raise ValueError(
                f"speeds must satisfy 0 < min_speed <= 1 <= max_speed <= 100, "
                f"not {self.min_speed}..{self.max_speed}"
            )
        if self.meshcat_dist_dir is None:
            self.meshcat_dist_dir = _installed_meshcat_dist()
        if self.schema_file is None:
            self.schema_file = self.lessons_dir / "lesson.schema.json"
        return self
