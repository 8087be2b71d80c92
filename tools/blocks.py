"""Generated blocks in the docs: ``<!-- NAME -->`` ... ``<!-- /NAME -->`` in README.md or a page
under docs/. The commands that measure a figure write it here (never typed by hand):

    python tools/blocks.py NAME -- COMMAND [ARGS...]         # the command's stdout (Markdown)
    python tools/blocks.py NAME --code -- COMMAND [ARGS...]  # the same as a code block (text)

Each block lives in exactly one file; the file is rewritten atomically (a temporary file renamed
over it), with the date of the run in the block's first line comment-free footer.
"""

from __future__ import annotations

import datetime
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def files() -> list[Path]:
    """README.md and every Markdown page under docs/."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def find(name: str) -> Path:
    """The one file that holds block ``name`` (an error line if none or several do)."""
    head, tail = f"<!-- {name} -->", f"<!-- /{name} -->"
    hits = [p for p in files() if head in (t := p.read_text()) and tail in t]
    if len(hits) != 1:
        where = ", ".join(str(p.relative_to(ROOT)) for p in hits) or "no file"
        raise SystemExit(f"error: block <!-- {name} --> must be in one file, found in: {where}")
    return hits[0]


def write(name: str, body: str, stamp: bool = True) -> Path:
    """Replace block ``name``'s content with ``body`` (plus the date it was measured)."""
    path = find(name)
    text = path.read_text()
    head, tail = f"<!-- {name} -->", f"<!-- /{name} -->"
    before, rest = text.split(head, 1)
    _, after = rest.split(tail, 1)
    body = body.strip("\n")
    if stamp:
        load = os.getloadavg()[0]
        body += (
            f"\n\n<small>Written {datetime.date.today().isoformat()} by the command that measured"
            f" it (load average {load:.1f} on {os.cpu_count()} cores).</small>"
        )
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(f"{before}{head}\n{body}\n{tail}{after}")
    tmp.replace(path)
    return path


def main(argv: list[str]) -> int:
    code = len(argv) > 1 and argv[1] == "--code"
    rest = [argv[0], *argv[2:]] if code else argv
    if len(rest) < 3 or rest[1] != "--":
        raise SystemExit("usage: python tools/blocks.py NAME [--code] -- COMMAND [ARGS...]")
    run = subprocess.run(rest[2:], capture_output=True, text=True, cwd=ROOT)
    if run.returncode != 0:
        raise SystemExit(f"error: {' '.join(rest[2:])} failed: {run.stderr.strip()[-400:]}")
    body = f"```\n{run.stdout.strip(chr(10))}\n```" if code else run.stdout
    print(f"wrote block {rest[0]} in {write(rest[0], body).relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
