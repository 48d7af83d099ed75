"""The pages the server writes itself: "no such page" (404) and a broken lesson's errors.

Why server side: the lesson page's script learns everything from the lesson's websocket,
which a lesson that does not load refuses, so the page would retry for ever ("Connection
lost — reconnecting…") without saying why. The page route knows at once (the catalogue
has loaded the file), so it answers with the loader's errors, each ``file:line: key:
message`` as ``adaptlab check`` prints them. The JSON API keeps its JSON errors
(server/app.py sends only non-API paths here).

Every text is escaped; the pages carry no script (the Content-Security-Policy allows
none inline, and none is needed) and use the lab's stylesheet. They are not cached: an
instructor fixes the file and reloads.
"""

from __future__ import annotations

from html import escape

from fastapi.responses import HTMLResponse

from adaptlab.server.catalogue import LessonEntry

_PAGE = """<!doctype html>
<html lang="en">
<head>
  <meta charset="utf-8">
  <meta name="viewport" content="width=device-width, initial-scale=1">
  <title>{title} — Adaptive Control Lab</title>
  <link rel="icon" href="/static/favicon.svg" type="image/svg+xml">
  <link rel="stylesheet" href="/static/css/lab.css">
</head>
<body class="catalogue-page {kind}">
  <header class="page-header">
    <nav><a href="/">← All lessons</a></nav>
    <h1>{title}</h1>
  </header>
  <main>
{body}
    <p><a href="/" data-testid="catalogue-link">Go to the catalogue of lessons</a></p>
  </main>
</body>
</html>
"""

_LONGEST_SHOWN = 200  # characters of an address or id echoed back


def _shown(text: str) -> str:
    """``text`` escaped for HTML, cut to a readable length."""
    if len(text) > _LONGEST_SHOWN:
        text = text[:_LONGEST_SHOWN] + "…"
    return escape(text)


def _page(title: str, kind: str, body: str, status: int) -> HTMLResponse:
    html = _PAGE.format(title=escape(title), kind=kind, body=body)
    return HTMLResponse(html, status_code=status, headers={"Cache-Control": "no-store"})


def not_found_page(path: str) -> HTMLResponse:
    """404 for ``path``: a lesson address names the missing lesson; any other says there
    is no page there. Both link to the catalogue."""
    prefix = "/lessons/"
    if path.startswith(prefix) and len(path) > len(prefix):
        lesson_id = path[len(prefix) :]
        title = "No such lesson"
        text = (
            f"There is no lesson “{_shown(lesson_id)}” on this server: the lesson does not "
            "exist (it may have been renamed or removed). The catalogue lists every "
            "lesson there is."
        )
    else:
        title = "Page not found"
        text = f"There is no page at {_shown(path)} on this server."
    body = f'    <div class="banner banner-warning" data-testid="not-found"><p>{text}</p></div>'
    return _page(title, "not-found-page", body, 404)


def broken_lesson_page(entry: LessonEntry) -> HTMLResponse:
    """The page of a lesson whose file does not load: its errors, and what to do.

    Status 200: the lesson exists (the catalogue lists it) and this is its page for now;
    it becomes the live lesson once the file is fixed.
    """
    problems = entry.problems()
    items = "\n".join(f"      <li><code>{escape(p)}</code></li>" for p in problems)
    errors = "an error" if len(problems) == 1 else f"{len(problems)} errors"
    body = (
        '    <div class="banner banner-danger" role="alert" data-testid="broken-lesson">\n'
        f"      <p><strong>This lesson cannot start: its file {escape(entry.path.name)} "
        f"has {errors}.</strong></p>\n"
        "      <p>Students: tell your instructor. Instructors: fix the file (or run "
        "<code>adaptlab check</code>) and reload this page; the server re-reads the file "
        "when it changes.</p>\n"
        "    </div>\n"
        f'    <ul class="lesson-problems" data-testid="lesson-problems">\n{items}\n    </ul>'
    )
    return _page(f"{entry.id}: the lesson file has errors", "broken-lesson-page", body, 200)
