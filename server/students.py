"""Who a browser is: a student id in a signed cookie, and the instructor's token.

No passwords. A student gives a display name (and a class code, when the instructor
made one) once; the server stores the student (server/database.py) and sets the
cookie ``adaptlab_student = <id>.<HMAC-SHA256(id)>``, HttpOnly and SameSite=Strict, so
a page script cannot read it and another site cannot send it. The key lives in the
data directory (``secret.key``, created on first start, mode 0600), so the cookie
survives server restarts; deleting the file signs every student out.

The instructor's token comes from ``ADAPTLAB_INSTRUCTOR_TOKEN`` or is generated at
start and printed with the instructor's URL; it is compared in constant time.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
from pathlib import Path

COOKIE = "adaptlab_student"
COOKIE_MAX_AGE_S = 365 * 24 * 3600
"""A school year and more: the cookie is what keeps a student's progress theirs."""


def load_secret(data_dir: Path) -> bytes:
    """The cookie key of this data directory (32 random bytes, made on first use)."""
    path = data_dir / "secret.key"
    data_dir.mkdir(parents=True, exist_ok=True)
    if not path.exists():
        key = secrets.token_bytes(32)
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "wb") as fh:
            fh.write(key)
    key = path.read_bytes()
    if len(key) < 32:
        raise ValueError(f"{path}: the cookie key is too short; delete the file to make a new one")
    return key


def sign(student_id: str, key: bytes) -> str:
    """The cookie value for ``student_id``."""
    mac = hmac.new(key, student_id.encode(), hashlib.sha256).hexdigest()
    return f"{student_id}.{mac}"


def verify(cookie: str | None, key: bytes) -> str | None:
    """The student id of a cookie value, or None if it is missing or forged."""
    if not cookie or len(cookie) > 200 or "." not in cookie:
        return None
    student_id, _, mac = cookie.rpartition(".")
    expected = hmac.new(key, student_id.encode(), hashlib.sha256).hexdigest()
    return student_id if hmac.compare_digest(mac, expected) else None


def token_matches(given: str | None, token: str) -> bool:
    """Constant-time comparison of an instructor token."""
    return given is not None and hmac.compare_digest(given.encode(), token.encode())
