"""The rough edges in a real browser: a mistyped lesson address, a lesson file with an
error, and the catalogue's paper headings and lesson order.

A server of its own (``python -m adaptlab.server.cli serve``, as a teacher starts it) serves a
temporary lessons directory: three copies of the server tests' fixture lesson under
papers 000 and 004, in an order their ``order`` keys set, and one lesson of paper 003
with an unknown key. Debian's chromium (never a downloaded browser) is driven by the
fixtures of test_lesson_page.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.browser.test_lesson_page import REPO, Server, Watched

pytestmark = pytest.mark.browser

FIXTURE = REPO / "tests" / "server" / "lessons" / "arm_test.yaml"


def _lesson(directory: Path, stem: str, title: str, paper: str, order: int) -> None:
    text = FIXTURE.read_text(encoding="utf-8")
    text = re.sub(r"(?m)^title: .*$", f'title: "{title}"', text, count=1)
    text = re.sub(r"(?m)^paper: .*$", f'paper: "{paper}"\norder: {order}', text, count=1)
    (directory / f"{stem}.yaml").write_text(text, encoding="utf-8")


@pytest.fixture(scope="module")
def rough_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, int]]:
    """The URL of a server on the temporary lessons, and the broken lesson's error line."""
    root = tmp_path_factory.mktemp("rough_edges")
    lessons = root / "lessons"
    lessons.mkdir()
    _lesson(lessons, "p000_a", "Comes last: order 50", "000", 50)
    _lesson(lessons, "p000_b", "Comes first: order 10", "000", 10)
    _lesson(lessons, "p004_c", "The only paper-004 lesson", "004", 100)
    broken = FIXTURE.read_text(encoding="utf-8").rstrip("\n") + "\ncolour: blue\n"
    (lessons / "p003_broken.yaml").write_text(broken, encoding="utf-8")
    env = {"ADAPTLAB_WARM_UP": "false", "ADAPTLAB_DATABASE_URL": None}
    server = Server(lessons=lessons, data=root / "data", env=env).start()
    try:
        yield server.url, broken.count("\n")
    finally:
        server.stop()


def test_the_catalogue_heads_each_paper_and_orders_its_lessons(
    watched: Watched, rough_url: tuple[str, int]
) -> None:
    url, line = rough_url
    page = watched.page
    page.goto(f"{url}/")
    headings = page.locator("[data-testid=paper-heading]")
    headings.first.wait_for()
    texts = [headings.nth(i).inner_text() for i in range(headings.count())]
    assert texts == [
        "Šelmić & Lewis, 2000: Neural network approximation of piecewise continuous "
        "functions: application to friction compensation",
        "Applied soft computing robot motion control",
        "Li, Liu & Yan, 2005: Adaptive neural-network control for redundant nonholonomic "
        "mobile modular manipulators",
    ]
    # The paper whose authors our copy does not give says so instead of guessing.
    venue_003 = page.locator("section[data-paper='003'] [data-testid=paper-venue]").inner_text()
    assert "authors not given" in venue_003
    cards = page.locator("section[data-paper='000'] .lesson-card")
    assert [cards.nth(i).get_attribute("data-lesson") for i in range(cards.count())] == [
        "p000_b",
        "p000_a",
    ]
    # The broken lesson is listed under its paper, marked, with its first error.
    broken = page.locator("section[data-paper='003'] [data-lesson=p003_broken]")
    assert "broken" in (broken.get_attribute("class") or "")
    warning = broken.locator("[data-testid=lesson-broken]").inner_text()
    assert f"p003_broken.yaml:{line}: colour: unknown key" in warning
    assert page.locator("[data-testid=status]").inner_text() == "4 lessons, 1 with errors."
    watched.assert_clean()


def test_a_broken_lesson_shows_its_errors_instead_of_reconnecting(
    watched: Watched, rough_url: tuple[str, int]
) -> None:
    url, line = rough_url
    page = watched.page
    page.goto(f"{url}/")
    page.locator("[data-lesson=p003_broken] a").click()
    page.wait_for_url("**/lessons/p003_broken")
    problems = page.locator("[data-testid=lesson-problems] li")
    assert problems.count() == 1
    assert problems.first.inner_text() == (
        f"p003_broken.yaml:{line}: colour: unknown key (not part of the lesson schema)"
    )
    assert "cannot start" in page.locator("[data-testid=broken-lesson]").inner_text()
    page.wait_for_timeout(2000)  # long enough for a lesson page's first reconnect
    assert "reconnecting" not in page.locator("body").inner_text()
    assert not [r for r in watched.requests if r.startswith("ws")], "a websocket was opened"
    watched.assert_clean()


def test_a_missing_lesson_is_a_404_page_with_a_way_back(
    watched: Watched, rough_url: tuple[str, int]
) -> None:
    url, _ = rough_url
    page = watched.page
    response = page.goto(f"{url}/lessons/nope")
    assert response is not None and response.status == 404
    assert page.locator("h1").inner_text() == "No such lesson"
    assert "does not exist" in page.locator("[data-testid=not-found]").inner_text()
    page.locator("[data-testid=catalogue-link]").click()
    page.wait_for_url(f"{url}/")
    page.locator("[data-testid=paper-heading]").first.wait_for()
    # The only error response was the 404 itself; the page broke no CSP rule.
    assert watched.bad_responses == [f"404 {url}/lessons/nope"]
    watched.bad_responses.clear()
    watched.console_errors = [e for e in watched.console_errors if "404" not in e]
    watched.assert_clean()
