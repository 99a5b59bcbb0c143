"""tools/check_doc_links.py: the docs' links and benchmarks/ paths name files that exist."""
from __future__ import annotations

import importlib.util
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("check_doc_links", ROOT / "tools" / "check_doc_links.py")
check_doc_links = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("check_doc_links", check_doc_links)
_spec.loader.exec_module(check_doc_links)

# links to files not written yet (none today)
PENDING: set[str] = set()


def _write(path: pathlib.Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


def test_checker_finds_broken_links_and_paths(tmp_path):
    _write(tmp_path / "benchmarks" / "exp" / "README.md",
           "# exp\n[data](data.json) [index](../README.md) [gone](old.png)\n")
    _write(tmp_path / "benchmarks" / "exp" / "data.json", "{}")
    _write(tmp_path / "benchmarks" / "README.md", "[exp](exp/README.md), [moved](monza_experiment.md)\n")
    _write(tmp_path / "docs" / "a.md", "\n".join([
        "see [the run](../benchmarks/exp/README.md#results) and [web](https://example.org/x.md), [top](#a)",
        "files in benchmarks/exp/data.json and `benchmarks/exp/*.json`.",
        "```bash",
        "pixelracer eval --json > benchmarks/monza_privileged_eval.json",
        "```",
        "![plot](../benchmarks/exp/plot.png) and benchmarks/nothing_*.json",
    ]) + "\n")
    _write(tmp_path / "README.md", "[docs](docs/a.md) [bench](benchmarks/README.md) benchmarks/\n")
    broken = {str(b) for b in check_doc_links.check(str(tmp_path))}
    assert broken == {
        "benchmarks/README.md:1: monza_experiment.md",
        "benchmarks/exp/README.md:2: old.png",
        "docs/a.md:4: benchmarks/monza_privileged_eval.json",
        "docs/a.md:6: ../benchmarks/exp/plot.png",
        "docs/a.md:6: benchmarks/nothing_*.json",
    }
    assert check_doc_links.main(["--root", str(tmp_path)]) == 1
    for name in ("benchmarks/README.md", "benchmarks/exp/README.md", "docs/a.md"):
        (tmp_path / name).unlink()
    assert check_doc_links.main(["--root", str(tmp_path)]) == 1   # README.md's links now point nowhere
    (tmp_path / "README.md").write_text("[bench](benchmarks/exp/data.json)\n")
    assert check_doc_links.main(["--root", str(tmp_path)]) == 0


def test_repo_docs_name_existing_files():
    broken = [b for b in check_doc_links.check(str(ROOT)) if b.target not in PENDING]
    assert not broken, "broken links or paths in the docs:\n" + "\n".join(map(str, broken))
