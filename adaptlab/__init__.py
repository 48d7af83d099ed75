"""Adaptive Control Lab: neural-network adaptive control of five robots, live in the browser.

One import package with two parts:

- :mod:`adaptlab.sim`: the numerics (plants, friction, approximators, controllers,
  references, the fixed-step closed loop); no web, no files.
- :mod:`adaptlab.server`: lessons, the web server, headless runs and the ``adaptlab`` CLI.

In a checkout the two parts live at the repository's top level (``sim/``, ``server/``)
and ``adaptlab/sim`` and ``adaptlab/server`` are symbolic links to them; a wheel holds
them as ordinary subpackages, next to the bundled lessons, pages and browser libraries.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("adaptlab")
except PackageNotFoundError:  # imported from a checkout that was never installed
    __version__ = "0+unknown"

_NOTEBOOK_API = ("run_lesson", "run_system", "RunResult", "RunSetupError")
"""Headless runs from Python (adaptlab.server.notebook, docs/notebook.md), importable
from the package itself. Loaded on first use: ``import adaptlab`` stays cheap."""


def __getattr__(name: str):
    if name in _NOTEBOOK_API:
        from adaptlab.server import notebook

        return getattr(notebook, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_NOTEBOOK_API])
