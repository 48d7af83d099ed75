"""The browser fixtures of test_lesson_page (a real server, Debian's chromium, a watched
page) for every browser test module; each module starts its own server."""

from tests.browser.test_lesson_page import base_url, browser, watched  # noqa: F401
