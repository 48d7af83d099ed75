"""The import names: everything lives under the one package ``adaptlab``.

``sim`` and ``server`` are folder names of the checkout, not import names: an import of
the bare ``sim`` or ``server`` would work from the repository's root (the current
directory is on ``sys.path``) and nowhere else, and would load a second copy of every
module beside ``adaptlab.sim``.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BARE_IMPORT = re.compile(r"^[ \t]*(from|import)[ \t]+(sim|server)(\.|[ \t]|$)", re.MULTILINE)


def test_no_source_file_imports_the_bare_folder_names() -> None:
    offenders = []
    for folder in ("sim", "server", "tests", "bench", "scripts"):
        for path in sorted((REPO / folder).rglob("*.py")):
            text = path.read_text()
            for match in BARE_IMPORT.finditer(text):
                line = text[: match.start()].count("\n") + 1
                offenders.append(f"{path.relative_to(REPO)}:{line}")
    assert not offenders, f"import adaptlab.sim / adaptlab.server instead: {offenders}"


def test_the_server_loads_no_module_outside_the_package(tmp_path: Path) -> None:
    """Imported from a directory that is not the checkout, the app and every system load
    only ``adaptlab.*`` modules of ours."""
    code = (
        "import sys, adaptlab.server.app, adaptlab.server.cli, adaptlab.server.systems\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('sim', 'server')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, check=True).stdout  # fmt: skip
    assert out.strip() == "[]"
