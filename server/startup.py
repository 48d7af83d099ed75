"""What ``adaptlab serve`` checks and says before it serves: that its port is free, that
the files its pages need are there, and where to point a browser.

Why: a teacher starts the lab minutes before a class, often from ``./scripts/start``.
A busy port has to say so in one sentence with the way out (uvicorn's own report is a
log line among others, printed after every lesson has loaded), and the first lines
printed have to be the address to open and how many lessons were found, with the broken
ones named, so a typo in a lesson file is seen before a student meets it. And a server
whose pages would hang at "Loading lesson..." (a browser library or the page files
missing: a checkout without ``npm ci``, an installation without them) must refuse to
start and say which file is missing and how to get it, instead of serving broken pages.
"""

from __future__ import annotations

import errno
import socket
from collections.abc import Mapping

from adaptlab.server.assets import VENDOR_DIRS
from adaptlab.server.catalogue import LessonEntry
from adaptlab.server.settings import Settings

ALL_INTERFACES = ("0.0.0.0", "::")


class PortUnavailableError(Exception):
    """The server cannot listen where it was asked to; the message says what to do."""


class MissingAssetsError(Exception):
    """Files the lesson pages need are missing; the message names each and the fix."""


PAGE_FILES = ("index.html", "lesson.html", "js/lesson.js", "css/lab.css")
"""Files of ``static_dir`` without which no page loads (a sample: the directory is one
tree, installed or not as a whole)."""


def check_assets(settings: Settings) -> None:
    """Raise MissingAssetsError unless the pages, the browser libraries (each
    :data:`~adaptlab.server.assets.VENDOR_DIRS` directory, non-empty), the meshcat viewer
    bundle and the lessons directory are where ``settings`` says."""
    missing: list[str] = []
    for name in PAGE_FILES:
        if not (settings.static_dir / name).is_file():
            missing.append(f"the page file {settings.static_dir / name} (ADAPTLAB_STATIC_DIR)")
    for library, sub in VENDOR_DIRS.items():
        folder = settings.node_modules_dir / sub
        if not folder.is_dir() or not any(folder.iterdir()):
            missing.append(f"the browser library {library}: {folder} (ADAPTLAB_NODE_MODULES_DIR)")
    viewer = settings.meshcat_dist_dir
    if viewer is None or not (viewer / "main.min.js").is_file():
        missing.append(f"the meshcat viewer bundle {viewer}/main.min.js (reinstall the "
                       "meshcat package, or set ADAPTLAB_MESHCAT_DIST_DIR)")  # fmt: skip
    if not settings.lessons_dir.is_dir():
        missing.append(f"the lessons directory {settings.lessons_dir} (--lessons DIR, or "
                       "`adaptlab lessons init DIR` for a copy of the bundled ones)")  # fmt: skip
    if missing:
        raise MissingAssetsError(
            "adaptlab serve: cannot start, the lesson pages would not load without:\n  "
            + "\n  ".join(missing)
            + "\nIn a checkout, run `npm ci` (or ./scripts/setup) for the browser libraries. "
            "An installed adaptlab carries them: reinstall it from a wheel built with "
            "`python -m build` (docs/install.md), not from a bare copy of the sources."
        )


def check_port(host: str, port: int) -> None:
    """Raise PortUnavailableError if nothing could listen on ``host:port`` now.

    Binds a socket exactly as uvicorn will (SO_REUSEADDR, IPv6 for a host with a colon)
    and closes it at once, so a port left in TIME_WAIT by a stopped lab counts as free but
    one another program listens on does not. Another program may still take the port in
    the instant between this check and uvicorn's bind; uvicorn then reports it itself.
    """
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    other = 8001 if port != 8001 else 8002
    try:
        with socket.socket(family, socket.SOCK_STREAM) as sock:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind((host, port))
    except socket.gaierror as exc:
        raise PortUnavailableError(
            f"adaptlab serve: there is no interface called {host!r} ({exc.strerror}); use "
            "--host 127.0.0.1 (this computer only) or --host 0.0.0.0 (a classroom network)"
        ) from None
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            reason = (
                f"port {port} is in use on {host}: another program (perhaps a lab "
                "started earlier) is listening there"
            )
        elif exc.errno == errno.EACCES:
            reason = f"this user may not listen on port {port} (ports below 1024 need root)"
        elif exc.errno == errno.EADDRNOTAVAIL:
            reason = f"{host} is not an address of this computer"
        else:
            reason = f"cannot listen on {host}:{port}: {exc.strerror or exc}"
        raise PortUnavailableError(
            f"adaptlab serve: {reason}. Stop that program, or pick another port with "
            f"--port {other} (adaptlab serve --port {other}, or ./scripts/start --port {other})."
        ) from None


def browser_url(settings: Settings) -> str:
    """The address to open on this computer (loopback when serving every interface)."""
    host = "127.0.0.1" if settings.host in ALL_INTERFACES else settings.host
    if ":" in host:
        host = f"[{host}]"
    return f"http://{host}:{settings.port}"


def startup_lines(settings: Settings, entries: Mapping[str, LessonEntry]) -> list[str]:
    """The lines ``adaptlab serve`` prints before it serves: lessons found (and the broken
    ones with their first error), the address to open, the instructor's gradebook."""
    url = browser_url(settings)
    broken = [e for e in entries.values() if e.lesson is None]
    count = f"{len(entries)} lesson{'' if len(entries) == 1 else 's'}"
    lines = [f"adaptlab: {count} found in {settings.lessons_dir}, {len(broken)} broken"]
    if not entries:
        lines.append("adaptlab: the catalogue will be empty; --lessons DIR names the directory")
    for entry in broken[:10]:
        lines.append(f"  broken: {entry.problems()[0]}")
    if len(broken) > 10:
        lines.append(f"  ... and {len(broken) - 10} more broken")
    if broken:
        lines.append("  (each broken lesson's page lists its errors; so does `adaptlab check`)")
    lines.append(f"Open {url} in a browser")
    if settings.host in ALL_INTERFACES:
        lines.append(
            f"  (other computers: http://<this computer's address>:{settings.port})"
        )
    lines.append(
        f"Instructor's gradebook: {url}/api/instructor/grades.csv?token="
        f"{settings.instructor_token} (keep this token to yourself)"
    )
    lines.append(f"Data (students, attempts) in {settings.data_dir}; stop the lab with Ctrl+C")
    return lines
