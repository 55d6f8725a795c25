#!/usr/bin/env python3
"""Strips outputs, execution counts and run metadata from Jupyter notebooks, so
that git holds no stale results (issue 7).

  scripts/strip_notebooks.py                 strip every notebooks/*.ipynb in place
  scripts/strip_notebooks.py FILE.ipynb ...  strip these
  scripts/strip_notebooks.py --check [...]   change nothing; exit 1 and name the
                                             notebooks that hold outputs (ctest runs this)

Standard library only. Kept: cells' sources and the kernelspec; dropped: outputs,
execution counts, per-cell run metadata (execution, collapsed, scrolled) and the
notebook's language_info (it records the Python version of the last run).
"""

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CELL_RUN_METADATA = ("execution", "collapsed", "scrolled", "ExecuteTime")


def stripped(notebook):
    """Returns (the stripped notebook, a list of what had to go)."""
    found = []
    for index, cell in enumerate(notebook.get("cells", [])):
        if cell.get("cell_type") == "code":
            if cell.get("outputs"):
                found.append(f"cell {index}: outputs")
            if cell.get("execution_count") is not None:
                found.append(f"cell {index}: execution_count")
            cell["outputs"] = []
            cell["execution_count"] = None
        metadata = cell.get("metadata", {})
        for key in CELL_RUN_METADATA:
            if key in metadata:
                found.append(f"cell {index}: metadata.{key}")
                del metadata[key]
    metadata = notebook.get("metadata", {})
    for key in ("language_info", "widgets"):
        if key in metadata:
            found.append(f"metadata.{key}")
            del metadata[key]
    return notebook, found


def text_of(notebook):
    return json.dumps(notebook, indent=1, ensure_ascii=False, sort_keys=True) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebooks", nargs="*", type=Path)
    parser.add_argument("--check", action="store_true", help="report, change nothing")
    args = parser.parse_args()
    paths = args.notebooks or sorted((ROOT / "notebooks").glob("*.ipynb"))
    if not paths:
        print("strip_notebooks: no notebooks found", file=sys.stderr)
        return 1
    dirty = 0
    for path in paths:
        original = path.read_text(encoding="utf-8")
        notebook, found = stripped(json.loads(original))
        if not found and text_of(notebook) == original:
            continue
        if args.check:
            dirty += 1
            what = ", ".join(found) if found else "not in the stripped layout"
            print(f"{path}: {what} (run scripts/strip_notebooks.py)")
        else:
            path.write_text(text_of(notebook), encoding="utf-8")
            print(f"stripped {path}")
    if args.check:
        if dirty:
            return 1
        print(f"strip_notebooks: {len(paths)} notebook(s) clean")
    return 0


if __name__ == "__main__":
    sys.exit(main())
