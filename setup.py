"""Build steps that pyproject.toml cannot declare: the wheel carries what the pages need.

An installed lab must serve working pages offline from any directory, so ``build_py``
copies into the wheel, next to the code (``adaptlab/``):

- ``lessons/`` (the bundled lessons and their schema) and ``static/`` (the pages);
- the browser libraries, from the npm packages of package-lock.json: for each
  ``VENDOR_DIRS`` entry of server/assets.py (read from that file, so the list is declared
  once) its built directory, plus the package's licence and package.json, into
  ``adaptlab/node_modules/<package>/``, the layout the server reads in a checkout.

The sdist gets the same library files (so a wheel built from it, which is what
``python -m build`` does, needs no npm). Nothing of node_modules is committed: a
checkout builds after ``npm ci``, and the build says so if it was not run. An editable
install copies nothing: the checkout's own folders are served.
"""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.command.sdist import sdist

HERE = Path(__file__).resolve().parent
PAGE_TREES = ("lessons", "static")
IGNORED = shutil.ignore_patterns("__pycache__", "*.pyc", ".*")


def vendor_dirs() -> dict[str, str]:
    """``VENDOR_DIRS`` of server/assets.py (package name -> its built subdirectory)."""
    source = (HERE / "adaptlab" / "server" / "assets.py").read_text(encoding="utf-8")
    for node in ast.parse(source).body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "VENDOR_DIRS" for t in node.targets
        ):
            return ast.literal_eval(node.value)
    raise RuntimeError("server/assets.py defines no VENDOR_DIRS")


def vendor_files(modules: Path) -> list[Path]:
    """Every file to ship from ``modules`` (a node_modules), relative to it."""
    files: list[Path] = []
    missing: list[str] = []
    for sub in vendor_dirs().values():
        package = modules / sub.split("/")[0]
        built = modules / sub
        if not built.is_dir():
            missing.append(str(built))
            continue
        files += [p.relative_to(modules) for p in sorted(built.rglob("*")) if p.is_file()]
        files += [p.relative_to(modules) for p in sorted(package.glob("LICENSE*"))]
        files.append((package / "package.json").relative_to(modules))
    if missing:
        raise SystemExit(
            "adaptlab build: the browser libraries are missing (" + ", ".join(missing)
            + "): run `npm ci` in the checkout first (package-lock.json pins them)"
        )
    return files


def copy_vendor(modules: Path, target: Path) -> None:
    for relative in vendor_files(modules):
        (target / relative).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(modules / relative, target / relative)


class BuildPyWithAssets(build_py):
    """build_py, then the lessons, pages and browser libraries into ``adaptlab/``."""

    def run(self) -> None:
        super().run()
        if self.editable_mode:
            return
        package = Path(self.build_lib) / "adaptlab"
        for tree in PAGE_TREES:
            shutil.rmtree(package / tree, ignore_errors=True)
            shutil.copytree(HERE / tree, package / tree, ignore=IGNORED)
        shutil.rmtree(package / "node_modules", ignore_errors=True)
        copy_vendor(HERE / "node_modules", package / "node_modules")


class SdistWithAssets(sdist):
    """sdist, plus the browser library files (the sdist has no package-lock install)."""

    def make_release_tree(self, base_dir: str, files: list[str]) -> None:
        super().make_release_tree(base_dir, files)
        copy_vendor(HERE / "node_modules", Path(base_dir) / "node_modules")


setup(cmdclass={"build_py": BuildPyWithAssets, "sdist": SdistWithAssets})
