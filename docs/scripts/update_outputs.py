"""Rewrite every ``output`` block of README.md and docs/ with what its ``python`` block prints.

The pages' examples are checked by ``tests/test_docs.py`` (each block's printed text must equal
the ``output`` block after it); after a change that moves their numbers, this writes the new
text, which the diff then shows for review. Runs every block (as the test does, each in a
fresh temporary folder).

    python docs/scripts/update_outputs.py [page.md ...]
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BLOCK = re.compile(r"^```python\n(?P<code>.*?)^```\n(?P<gap>\s*)^```output\n(?P<out>.*?)^```\n",
                   re.S | re.M)


def update(page: Path) -> int:
    """Rewrite ``page``'s output blocks; the number that changed."""
    text = page.read_text(encoding="utf-8")
    changed = 0

    def run(m: re.Match) -> str:
        nonlocal changed
        out = io.StringIO()
        here = os.getcwd()
        with tempfile.TemporaryDirectory() as folder:
            os.chdir(folder)
            try:
                with contextlib.redirect_stdout(out):
                    exec(compile(m["code"], str(page), "exec"), {"__name__": "__main__"})
            finally:
                os.chdir(here)
        if out.getvalue() != m["out"]:
            changed += 1
        return f"```python\n{m['code']}```\n{m['gap']}```output\n{out.getvalue()}```\n"

    new = BLOCK.sub(run, text)
    if new != text:
        page.write_text(new, encoding="utf-8")
    return changed


def main() -> None:
    """Rewrite the pages named on the command line (default: README.md and docs/)."""
    pages = [Path(p) for p in sys.argv[1:]] or [ROOT / "README.md",
                                                *sorted((ROOT / "docs").rglob("*.md"))]
    for page in pages:
        n = update(page)
        if n:
            print(f"{page.relative_to(ROOT) if page.is_absolute() else page}: {n} output "
                  f"block(s) rewritten")


if __name__ == "__main__":
    main()
