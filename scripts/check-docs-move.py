#!/usr/bin/env python3
"""Checks that moving the README into docs/ lost no number: every number of the README at
REVISION (a git revision, default a35764b, the last commit with the long README) must
appear in README.md or a Markdown file under docs/. Prints the numbers that do not, with
their line in the old README, and exits 1 if any.

    python3 scripts/check-docs-move.py [REVISION]
"""
import pathlib, re, subprocess, sys

root = pathlib.Path(__file__).resolve().parent.parent
revision = sys.argv[1] if len(sys.argv) > 1 else "a35764b"
old = subprocess.run(["git", "show", f"{revision}:README.md"], cwd=root, check=True, capture_output=True, text=True).stdout
now = (root / "README.md").read_text() + "".join(p.read_text() for p in sorted((root / "docs").rglob("*.md")))
# A number: digits with optional separators and decimals, e.g. 0.936, 1,203, 2026-12-16, 42.5.
number = re.compile(r"(?<![\w.])[-−+]?\d[\d,]*(?:\.\d+)?(?:e-?\d+)?(?![\w])")
missing = []
for line_no, line in enumerate(old.splitlines(), 1):
    for m in number.finditer(line):
        token = m.group(0).lstrip("+-−").rstrip(",")
        if token not in now:
            missing.append((line_no, token, line.strip()[:100]))
total = sum(len(number.findall(l)) for l in old.splitlines())
print(f"check-docs-move: {total} numbers in README.md at {revision}; {len(missing)} not found in README.md or docs/")
for line_no, token, text in missing:
    print(f"  line {line_no}: {token}   ({text})")
sys.exit(1 if missing else 0)
