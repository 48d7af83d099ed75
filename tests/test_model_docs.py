"""The model pages in docs/models/ are the repository's own record of what each system
simulates; code, lessons and tests cite them as ``docs/models/<page>.md (<letter>)``.

Checked here, over the repository's text files:
1. nothing cites the planning document that used to live outside the repository (a
   clone does not have it): no "SPEC" citation and no path into ``shared/models``,
   except on the model pages, which may say where the code departs from it;
2. every citation of a page names an existing page and, when a section letter follows,
   a ``## (<letter>)`` heading of that page (and an assumption number "(e) A3" one that
   section lists);
3. every page has the seven sections (a)-(g) in order, with the titles of the index, a
   non-empty parameter table in (d) and numbered assumptions in (e); every relative link
   of the pages and of the README resolves, and the index links every page;
4. every parameter a system's table declares (sim/parameters.py) has a row in its page's
   table (d), and the row's value column shows the table's default.
"""

from __future__ import annotations

import importlib
import math
import re
from pathlib import Path

import pytest

from adaptlab.server.systems import SYSTEMS
from adaptlab.sim.parameters import Spec, Table

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "docs" / "models"
INDEX = MODELS / "README.md"

#: What a page has, in this order (docs/models/README.md explains each section).
SECTIONS = {
    "a": "Plant",
    "b": "Controllers",
    "c": "Reference and disturbance",
    "d": "Parameters",
    "e": "Assumptions where the paper is silent",
    "f": "Not modelled",
    "g": "What the lab reproduces and how well",
}
#: experiment.system -> its page.
SYSTEM_PAGES = {
    "two_link_arm": "p000_two_link_arm.md",
    "unicycle": "p001_unicycle.md",
    "flexible_link": "p002_flexible_link.md",
    "dd_arm": "p003_dd_arm.md",
    "mobile_manipulator": "p004_mobile_manipulator.md",
}

SCANNED_DIRS = ("sim", "server", "lessons", "tests", "docs", "bench", "scripts", "static")
SCANNED_FILES = ("README.md", "CHANGELOG.md", "Dockerfile", "pyproject.toml")
SKIPPED_DIRS = {"__pycache__", "node_modules", ".venv", ".git", ".mypy_cache", ".pytest_cache"}
THIS_FILE = Path(__file__).resolve()

# The old citations: "SPEC.md section 1(a)", "SPEC 3(b)", "[SPEC 0]", a path into it.
OLD_CITATION = re.compile(r"\bSPEC\b|shared/models")
# docs/models/<page>.md, then optionally a section letter, and after (e) an assumption
# number; a comment marker or indentation may come between them in wrapped text.
CITATION = re.compile(
    r"docs/models/(?P<page>[A-Za-z0-9_-]+\.md)"
    r"(?:[ \t]*(?:\n[ \t]*(?:#+|//|\*)?)?[ \t]*\((?P<letter>[a-z])\)"
    r"(?:[ \t]*[,;.]?[ \t]*A(?P<number>\d+)\b)?)?"
)
LINK = re.compile(r"\]\(([^)\s]+)\)")


def _text_files() -> list[Path]:
    """The repository's text files that the checks read (binary files are skipped)."""
    files = [ROOT / f for f in SCANNED_FILES if (ROOT / f).is_file()]
    for top in SCANNED_DIRS:
        for path in sorted((ROOT / top).rglob("*")):
            if path.is_file() and not SKIPPED_DIRS & set(path.relative_to(ROOT).parts):
                files.append(path)
    out = []
    for path in files:
        if path.resolve() == THIS_FILE:
            continue  # it names what it looks for
        try:
            path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue
        out.append(path)
    return out


def _line(text: str, at: int) -> int:
    return text.count("\n", 0, at) + 1


def _pages() -> list[Path]:
    return sorted(p for p in MODELS.glob("*.md") if p.name != "README.md")


def _sections(page: Path) -> dict[str, str]:
    """Section letter -> its text (from its heading to the next ``## `` heading)."""
    out: dict[str, str] = {}
    parts = re.split(r"^## ", page.read_text(encoding="utf-8"), flags=re.M)
    for part in parts[1:]:
        m = re.match(r"\(([a-z])\)", part)
        if m:
            out[m.group(1)] = part
    return out


def _table_rows(section: str) -> list[list[str]]:
    """Cells of the data rows of the markdown tables in ``section``: in each block of
    lines that start with "|", the lines after the header and its "|---|" separator."""
    rows: list[list[str]] = []
    block: list[list[str]] = []
    for line in [*section.splitlines(), ""]:
        line = line.strip()
        if line.startswith("|"):
            block.append([c.strip() for c in line.strip("|").split("|")])
            continue
        if len(block) > 2 and all(re.fullmatch(r":?-{3,}:?", c) for c in block[1]):
            rows.extend(block[2:])
        block = []
    return rows


def test_nothing_cites_the_old_specification() -> None:
    found = []
    for path in _text_files():
        if MODELS in path.parents:
            continue  # a page may say where the code departs from that plan
        text = path.read_text(encoding="utf-8")
        for m in OLD_CITATION.finditer(text):
            found.append(f"{path.relative_to(ROOT)}:{_line(text, m.start())}: {m.group(0)!r}")
    assert not found, (
        "these still cite the specification outside the repository; cite the model page "
        "instead, docs/models/<page>.md (<section>):\n  " + "\n  ".join(found)
    )


def test_every_citation_names_an_existing_page_and_section() -> None:
    sections = {p.name: _sections(p) for p in _pages()}
    sections[INDEX.name] = _sections(INDEX) if INDEX.exists() else {}
    bad, n = [], 0
    for path in _text_files():
        text = path.read_text(encoding="utf-8")
        for m in CITATION.finditer(text):
            n += 1
            where = f"{path.relative_to(ROOT)}:{_line(text, m.start())}"
            page, letter, number = m.group("page"), m.group("letter"), m.group("number")
            if page not in sections:
                bad.append(f"{where}: no page docs/models/{page}")
            elif letter and letter not in sections[page]:
                bad.append(f"{where}: docs/models/{page} has no section ({letter})")
            elif number and not re.search(rf"\bA{number}\b", sections[page][letter]):
                bad.append(f"{where}: docs/models/{page} ({letter}) lists no A{number}")
    assert n > 0, "no citation of docs/models/ found: the pattern no longer matches"
    assert not bad, "citations that lead nowhere:\n  " + "\n  ".join(bad)


def test_the_index_links_every_page() -> None:
    index = INDEX.read_text(encoding="utf-8")
    linked = set(LINK.findall(index))
    expected = set(SYSTEM_PAGES.values()) | {p.name for p in _pages()}
    missing = sorted(expected - linked)
    assert not missing, f"docs/models/README.md does not link {missing}"


@pytest.mark.parametrize("page", sorted(SYSTEM_PAGES.values()))
def test_each_page_has_the_seven_sections_and_a_parameter_table(page: str) -> None:
    path = MODELS / page
    assert path.is_file(), f"docs/models/{page} is missing"
    text = path.read_text(encoding="utf-8")
    number = page[1:4]
    assert text.startswith(f"# Paper {number}: "), (
        f"docs/models/{page} must start with '# Paper {number}: <title> (<authors>, ...)'"
    )
    headings = re.findall(r"^## \(([a-z])\) (.+?)\s*$", text, flags=re.M)
    got = [f"({k}) {title}" for k, title in headings]
    want = [f"({k}) {title}" for k, title in SECTIONS.items()]
    assert got == want, f"docs/models/{page}: sections {got}, expected {want}"
    sections = _sections(path)
    rows = _table_rows(sections["d"])
    assert rows, f"docs/models/{page} (d) has no parameter table with rows"
    assert all(len(r) >= 4 for r in rows), (
        f"docs/models/{page} (d): every row needs name, value, unit and source columns"
    )
    assert re.search(r"\bA1\b", sections["e"]), f"docs/models/{page} (e) numbers no A1"


def test_relative_links_resolve() -> None:
    bad = []
    for doc in [ROOT / "README.md", INDEX, *_pages()]:
        if not doc.exists():
            continue
        text = doc.read_text(encoding="utf-8")
        for m in LINK.finditer(text):
            target = m.group(1).split("#", 1)[0]
            if not target or re.match(r"[a-z]+:", target):
                continue  # an anchor on the page, or an absolute URL
            if not (doc.parent / target).exists():
                bad.append(f"{doc.relative_to(ROOT)}:{_line(text, m.start())}: {target}")
    assert not bad, "links to files that do not exist:\n  " + "\n  ".join(bad)


# -- 4. the parameter tables against the pages -----------------------------------------

_NUMBER = re.compile(
    r"""(?P<sign>[-−])?\s*
        (?:
          (?P<pi_coef>\d+(?:\.\d+)?)?\s*(?:\\pi|π)(?:\s*/\s*(?P<pi_div>\d+(?:\.\d+)?))?
        | (?P<mant>\d+(?:[\u00a0\u2009]\d{3})+(?![\d.])|\d+(?:\.\d+)?|\.\d+)
          (?:
            [eE](?P<exp>[-+]?\d+)
          | \s*(?:\\times|\\cdot|×|·)\s*10\s*\^\s*\{?(?P<exp2>[-+]?\d+)\}?
          )?
        )""",
    re.X,
)


def _numbers(text: str) -> list[tuple[float, float]]:
    """(value, tolerance) of each number written in ``text``: decimals, 1e-3,
    4 \\times 10^{-7}, pi/2, 2π/10, thousands split by a thin space. The tolerance is half
    a unit of the last digit written when at least 3 significant digits are written (a
    rounded value), else 0 (exact)."""
    out = []
    text = text.replace("$", " ").replace("−", "-")
    for m in _NUMBER.finditer(text):
        sign = -1.0 if m.group("sign") else 1.0
        if m.group("mant") is None:
            coef = float(m.group("pi_coef") or 1.0)
            div = float(m.group("pi_div") or 1.0)
            out.append((sign * coef * math.pi / div, 1e-9))
            continue
        mant = re.sub(r"[\u00a0\u2009]", "", m.group("mant"))
        exp_text = m.group("exp") or m.group("exp2")
        exp = int(exp_text) if exp_text else 0
        value = sign * float(mant) * 10.0**exp
        decimals = len(mant.split(".")[1]) if "." in mant else 0
        significant = len(mant.replace(".", "").lstrip("0"))
        tol = 0.5 * 10.0 ** (exp - decimals) if significant >= 3 else 0.0
        out.append((value, tol))
    return out


def _shows_number(cell: str, x: float) -> bool:
    return any(abs(v - x) <= tol + 1e-9 * max(abs(x), 1e-300) for v, tol in _numbers(cell))


_TRUE, _FALSE = {"true", "on", "yes"}, {"false", "off", "no"}


def _shows_default(cell: str, spec: Spec) -> bool:
    """Whether a value cell shows the spec's default (every component of a vector)."""
    d = spec.default
    if spec.kind == "bool":
        words = set(re.findall(r"[a-z]+", cell.lower()))
        return bool(words & (_TRUE if d else _FALSE))
    if spec.kind == "choice":
        return re.search(rf"(?<![\w]){re.escape(str(d))}(?![\w])", cell) is not None
    values = [d] if spec.kind != "vector" or not hasattr(d, "__len__") else list(d)
    return all(_shows_number(cell, float(v)) for v in values)


def _system_specs(system: str) -> list[Spec]:
    """Every spec of ``system``'s tables, with each default a table gives it (paper 003's
    gains have one default per controller kind, a table per kind)."""
    for model, builder in SYSTEMS.items():
        if model.model_fields["system"].annotation.__args__[0] == system:
            module = importlib.import_module(builder.__module__)
            break
    else:
        raise AssertionError(f"no system {system!r} in server/systems")
    tables: list[Table] = []
    for v in vars(module).values():
        if isinstance(v, Table):
            tables.append(v)
        elif isinstance(v, dict) and v and all(isinstance(t, Table) for t in v.values()):
            tables.extend(v.values())  # one table per controller kind
    seen, specs = set(), []
    for table in tables:
        for spec in table:
            key = (spec.path, repr(spec.default))
            if key not in seen:
                seen.add(key)
                specs.append(spec)
    return specs


def test_defaults_are_read_from_text_as_written() -> None:
    """The reader of numbers in a value cell, on the forms the pages use."""
    assert _shows_number("9.8", 9.8) and not _shows_number("9.81", 9.8)
    assert _shows_number("5 (each joint)", 5.0) and _shows_number("(0.2, -0.2, 0)", -0.2)
    assert _shows_number("1e-3", 0.001) and _shows_number("$4 \\times 10^{-7}$", 4e-7)
    assert _shows_number("2π/10", 2 * math.pi / 10) and _shows_number("π/2", math.pi / 2)
    assert _shows_number("5.56", 50 / 9) and not _shows_number("6", 50 / 9)
    assert _shows_number("1.745", 1.745) and not _shows_number("1", 0.95)
    assert _shows_number("10\u2009000", 1e4) and _shows_number("−8, 10", -8.0)
    assert _shows_number("100, 300, 900", 300.0) and not _shows_number("100 300", 100300.0)


@pytest.mark.parametrize("system", sorted(SYSTEM_PAGES))
def test_every_table_parameter_has_its_default_on_the_page(system: str) -> None:
    page = MODELS / SYSTEM_PAGES[system]
    assert page.is_file(), f"docs/models/{page.name} is missing"
    sections = _sections(page)
    assert "d" in sections, f"docs/models/{page.name} has no section (d)"
    rows = _table_rows(sections["d"])
    problems = []
    for spec in _system_specs(system):
        name = re.compile(rf"(?<![\w.]){re.escape(spec.path)}(?![\w])")
        named = [r for r in rows if name.search(r[0])]
        if not named:
            problems.append(f"{spec.path}: no row in (d)")
        elif not any(len(r) > 1 and _shows_default(r[1], spec) for r in named):
            problems.append(
                f"{spec.path}: the table's default {spec.default_value()!r} is not in the "
                f"value column of {[r[1] if len(r) > 1 else '' for r in named]}"
            )
    assert not problems, f"docs/models/{page.name} (d):\n  " + "\n  ".join(problems)
