"""A throw-away PostgreSQL server for the tests: Debian's binaries, a temp directory.

:func:`running_postgres` runs ``initdb`` and ``pg_ctl start`` in a fresh directory
(trust authentication, fsync off: nothing here needs to survive a crash) on a free
127.0.0.1 port, with its unix socket in the same directory, and yields a SQLAlchemy URL
of its ``postgres`` database; it stops the server and deletes the directory after.
The whole start takes about a second.

PostgreSQL refuses to run as root, and the tests run as root in CI: then every server
command runs as the ``postgres`` OS user (``runuser -u postgres --``), in a directory
owned by that user. Missing binaries FAIL the test (never skip), with what to install:
a database test that silently skips is a database nobody tested.

The fixture :func:`postgres_url` is module-scoped: a test module gets one server, and
:func:`create_database` gives each test its own empty database on it.
"""

from __future__ import annotations

import contextlib
import os
import pwd
import shutil
import socket
import subprocess
import tempfile
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy.engine import make_url

INSTALL_HINT = (
    "install Debian's `postgresql` package (apt-get install postgresql), or point "
    "ADAPTLAB_PG_BIN at a directory holding initdb and pg_ctl"
)
SERVER_USER = "postgres"
START_TIMEOUT_S = 10


def find_bin_dir() -> Path:
    """The directory of ``initdb`` and ``pg_ctl``: ``$ADAPTLAB_PG_BIN``, the newest
    ``/usr/lib/postgresql/<version>/bin`` (Debian keeps them off PATH), or PATH."""
    candidates: list[Path] = []
    if os.environ.get("ADAPTLAB_PG_BIN"):
        candidates.append(Path(os.environ["ADAPTLAB_PG_BIN"]))
    versions = Path("/usr/lib/postgresql").glob("*/bin")
    candidates += sorted(versions, key=lambda p: _version(p.parent.name), reverse=True)
    on_path = shutil.which("pg_ctl")
    if on_path:
        candidates.append(Path(on_path).parent)
    for candidate in candidates:
        if (candidate / "initdb").is_file() and (candidate / "pg_ctl").is_file():
            return candidate
    pytest.fail(
        "PostgreSQL server binaries (initdb, pg_ctl) not found in /usr/lib/postgresql/*/bin "
        f"or on PATH: {INSTALL_HINT}",
        pytrace=False,
    )


def _version(name: str) -> tuple[int, ...]:
    return tuple(int(part) for part in name.split(".") if part.isdigit())


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@contextlib.contextmanager
def running_postgres() -> Iterator[str]:
    """Start a PostgreSQL server; yields ``postgresql+psycopg://postgres@127.0.0.1:<port>/postgres``."""
    bin_dir = find_bin_dir()
    as_root = os.geteuid() == 0
    prefix = ["runuser", "-u", SERVER_USER, "--"] if as_root else []
    if as_root:
        try:
            user = pwd.getpwnam(SERVER_USER)
        except KeyError:
            pytest.fail(f"no OS user {SERVER_USER!r} to run PostgreSQL as: {INSTALL_HINT}")
    root = Path(tempfile.mkdtemp(prefix="adaptlab-pg-"))
    data = root / "data"
    log = root / "server.log"

    def run(*command: str) -> None:
        done = subprocess.run(
            [*prefix, *command], capture_output=True, text=True, timeout=60, check=False
        )
        if done.returncode != 0:
            server_log = log.read_text(errors="replace")[-2000:] if log.exists() else ""
            pytest.fail(
                f"{' '.join(command)} failed ({done.returncode}):\n{done.stdout}{done.stderr}"
                f"{server_log}",
                pytrace=False,
            )

    started = False
    try:
        if as_root:
            os.chown(root, user.pw_uid, user.pw_gid)
        run(
            str(bin_dir / "initdb"),
            "-D", str(data),
            "-U", "postgres",
            "-A", "trust",
            "-E", "UTF8",
            "--locale=C",
            "--no-sync",
            "--no-instructions",
        )  # fmt: skip
        port = _free_port()
        with (data / "postgresql.conf").open("a") as conf:
            # Only this test may connect: loopback and a socket in the private directory.
            conf.write(
                f"\nport = {port}\nlisten_addresses = '127.0.0.1'\n"
                f"unix_socket_directories = '{root}'\n"
                "fsync = off\nsynchronous_commit = off\nfull_page_writes = off\n"
            )
        run(
            str(bin_dir / "pg_ctl"),
            "-D", str(data),
            "-l", str(log),
            "-w",
            "-t", str(START_TIMEOUT_S),
            "start",
        )  # fmt: skip
        started = True
        yield f"postgresql+psycopg://postgres@127.0.0.1:{port}/postgres"
    finally:
        if started:
            stop = [str(bin_dir / "pg_ctl"), "-D", str(data), "-m", "immediate", "-w", "stop"]
            subprocess.run(
                [*prefix, *stop],
                capture_output=True,
                timeout=60,
                check=False,
            )
        shutil.rmtree(root, ignore_errors=True)


def create_database(url: str, name: str | None = None) -> str:
    """Create an empty database on the server of ``url``; returns its URL."""
    import psycopg
    from psycopg import sql

    parsed = make_url(url)
    name = name or f"test_{uuid.uuid4().hex[:12]}"
    conninfo = parsed.set(drivername="postgresql").render_as_string(hide_password=False)
    with psycopg.connect(conninfo, autocommit=True) as connection:
        connection.execute(sql.SQL("CREATE DATABASE {}").format(sql.Identifier(name)))
    return parsed.set(database=name).render_as_string(hide_password=False)


@pytest.fixture(scope="module")
def postgres_url() -> Iterator[str]:
    """A running PostgreSQL server's URL for one test module."""
    with running_postgres() as url:
        yield url
