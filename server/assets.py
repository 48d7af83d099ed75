"""Static files: the lesson pages (static/), the vendored browser libraries and the
meshcat viewer bundle, each served with an ETag and a gzip body compressed once.

The viewer bundle alone is ~1 MB; gzipping it per request for a class of thirty would
cost seconds of CPU at the start of every lesson, so :class:`AssetFiles` keeps the
compressed body of each file (until the file changes). Nothing outside a directory is
ever served (``..`` and links out are refused with 404).
"""

from __future__ import annotations

import gzip
import hashlib
import mimetypes
import threading
from dataclasses import dataclass
from pathlib import Path

from fastapi import HTTPException, Request
from fastapi.responses import Response

from adaptlab.server.settings import Settings

VENDOR_DIRS = {"uplot": "uplot/dist", "katex": "katex/dist", "marked": "marked/lib"}
"""/vendor/<name>/ -> node_modules/<path>: only the built files, never a package's sources."""

VENDOR_CACHE = "public, max-age=86400"
"""npm and pip pin the vendored versions, so a browser may keep them for a day."""

_COMPRESSIBLE = ("text/", "application/javascript", "application/json", "image/svg+xml")
mimetypes.add_type("text/javascript", ".js")
mimetypes.add_type("text/javascript", ".mjs")
mimetypes.add_type("font/woff2", ".woff2")
mimetypes.add_type("image/svg+xml", ".svg")


class AssetFiles:
    """Files under one directory, served with ETag and a gzip body compressed once.

    The viewer bundle alone is ~1 MB; gzipping it per request for a class of thirty
    would cost seconds of CPU at the start of every lesson.
    """

    MAX_CACHED_BYTES = 8 * 1024 * 1024

    def __init__(self, directory: Path | None, cache_control: str) -> None:
        self.directory = None if directory is None else directory.resolve()
        self.cache_control = cache_control
        self._gzip: dict[tuple[Path, int], bytes] = {}
        self._lock = threading.Lock()

    def _resolve(self, relative: str) -> Path:
        if self.directory is None or not self.directory.is_dir():
            raise HTTPException(404, "this asset directory is not installed (run `npm ci`)")
        try:
            target = (self.directory / relative).resolve()
            found = target.is_relative_to(self.directory) and target.is_file()
        except (OSError, ValueError):  # a name too long, a NUL byte: no such file either
            found = False
        if not found:
            raise HTTPException(404, f"no file {relative[:200]!r}")
        return target

    def response(self, relative: str, request: Request) -> Response:
        """The file at ``relative`` (404 outside the directory or if missing)."""
        path = self._resolve(relative)
        stat = path.stat()
        etag = (
            '"'
            + hashlib.blake2s(
                f"{path}:{stat.st_mtime_ns}:{stat.st_size}".encode(), digest_size=8
            ).hexdigest()
            + '"'
        )
        headers = {"ETag": etag, "Cache-Control": self.cache_control, "Vary": "Accept-Encoding"}
        if request.headers.get("if-none-match") == etag:
            return Response(status_code=304, headers=headers)
        media_type = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
        if media_type.startswith("text/"):
            media_type += "; charset=utf-8"
        wants_gzip = "gzip" in request.headers.get("accept-encoding", "")
        compressible = (
            media_type.startswith(_COMPRESSIBLE) and 1024 < stat.st_size <= self.MAX_CACHED_BYTES
        )
        if wants_gzip and compressible:
            key = (path, stat.st_mtime_ns)
            with self._lock:
                body = self._gzip.get(key)
            if body is None:
                body = gzip.compress(path.read_bytes(), compresslevel=6, mtime=0)
                with self._lock:
                    self._gzip = {k: v for k, v in self._gzip.items() if k[0] != path}
                    self._gzip[key] = body
            headers["Content-Encoding"] = "gzip"
            return Response(body, media_type=media_type, headers=headers)
        return Response(path.read_bytes(), media_type=media_type, headers=headers)


@dataclass(frozen=True)
class Assets:
    """Every file tree the server serves: ``static`` (pages, revalidated on every load),
    ``vendor`` libraries by name and the ``meshcat`` viewer bundle (cached a day)."""

    static: AssetFiles
    vendor: dict[str, AssetFiles]
    meshcat: AssetFiles

    @classmethod
    def from_settings(cls, settings: Settings) -> Assets:
        modules = settings.node_modules_dir
        return cls(
            static=AssetFiles(settings.static_dir, "no-cache"),
            vendor={
                name: AssetFiles(None if modules is None else modules / sub, VENDOR_CACHE)
                for name, sub in VENDOR_DIRS.items()
            },
            meshcat=AssetFiles(settings.meshcat_dist_dir, VENDOR_CACHE),
        )

    def vendor_file(self, library: str, relative: str, request: Request) -> Response:
        """``/vendor/{library}/{relative}`` (404 for a library that is not vendored)."""
        files = self.vendor.get(library)
        if files is None:
            raise HTTPException(404, f"no vendored library {library!r}")
        return files.response(relative, request)
