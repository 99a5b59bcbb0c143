#!/usr/bin/env python3
"""Check that the docs' links and benchmark paths name files that exist.

usage:
    python tools/check_doc_links.py [--root DIR]

Reads README.md, docs/*.md and benchmarks/**/*.md and checks
  * every relative markdown link or image, `[text](target)` (resolved against the file's folder;
    URLs and `#anchors` are skipped, a `#fragment` is dropped), and
  * every path written as `benchmarks/...` in the text, code blocks included (resolved against the
    repository root; a `*` is a glob that must match at least one file).
Prints one line per broken reference, `file:line: target`, and exits 1 if there is any.
"""
from __future__ import annotations

import argparse
import glob
import os
import re
import sys
from dataclasses import dataclass

LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
BENCH_PATH = re.compile(r"(?<![\w./-])benchmarks/[\w.*/-]*")
URL = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")


@dataclass(frozen=True)
class Broken:
    file: str      # relative to the root
    line: int
    target: str    # as written

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.target}"


def doc_files(root: str) -> list[str]:
    """README.md, docs/*.md and benchmarks/**/*.md under root (relative paths, sorted)."""
    names = ["README.md"] if os.path.isfile(os.path.join(root, "README.md")) else []
    names += glob.glob("docs/*.md", root_dir=root)
    names += glob.glob("benchmarks/**/*.md", root_dir=root, recursive=True)
    return sorted(set(n.replace(os.sep, "/") for n in names))


def _exists(path: str) -> bool:
    if "*" in path or "?" in path:
        return bool(glob.glob(path))
    return os.path.exists(path)


def check_file(root: str, name: str) -> list[Broken]:
    with open(os.path.join(root, name), encoding="utf-8") as f:
        lines = f.read().splitlines()
    here = os.path.dirname(os.path.join(root, name))
    broken = []
    for number, line in enumerate(lines, 1):
        for m in LINK.finditer(line):
            target = m.group(1)
            if URL.match(target) or target.startswith("#"):
                continue
            path = target.split("#", 1)[0]
            if path and not _exists(os.path.normpath(os.path.join(here, path))):
                broken.append(Broken(name, number, target))
        for m in BENCH_PATH.finditer(line):
            target = m.group(0).rstrip(".")
            if not _exists(os.path.join(root, target)):
                broken.append(Broken(name, number, target))
    return list(dict.fromkeys(broken))   # one report per line and target


def check(root: str, files: list[str] | None = None) -> list[Broken]:
    """Every broken reference in the files (default: doc_files(root))."""
    return [b for name in (doc_files(root) if files is None else files) for b in check_file(root, name)]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--root", default=os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                   help="the repository root (default: this script's repository)")
    a = p.parse_args(argv)
    files = doc_files(a.root)
    broken = check(a.root, files)
    for b in broken:
        print(b)
    print(f"{len(files)} files checked, {len(broken)} broken references", file=sys.stderr)
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
