#!/usr/bin/env python3
"""Executes one notebook top to bottom for ctest (nbconvert --execute) and
reports its wall time. Exits 77 (ctest SKIP_RETURN_CODE) with a message when a
--requires path is absent, else nbconvert's exit status (non-zero when a cell
raises, e.g. a failed headline assertion in the last cell)."""

import argparse
import subprocess
import sys
import time
from pathlib import Path

SKIP = 77


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebook", type=Path)
    parser.add_argument("--output-dir", type=Path, required=True)
    parser.add_argument("--python", default=sys.executable)
    parser.add_argument("--requires", type=Path, action="append", default=[])
    parser.add_argument("--timeout", type=int, default=600, help="per cell [s]")
    args = parser.parse_args()
    for required in args.requires:
        if not required.exists():
            print(f"SKIPPED: {args.notebook.name}: {required} is absent "
                  "(the recorded tracks beside the clone; configure with -DINTERCEPT_SHARED_DIR=DIR or set INTERCEPT_SHARED_DIR)")
            return SKIP
    args.output_dir.mkdir(parents=True, exist_ok=True)
    command = [args.python, "-m", "nbconvert", "--to", "notebook", "--execute",
               f"--ExecutePreprocessor.timeout={args.timeout}",
               "--output-dir", str(args.output_dir), str(args.notebook)]
    print(" ".join(command), flush=True)
    start = time.monotonic()
    status = subprocess.call(command)
    print(f"{args.notebook.name}: exit {status} after {time.monotonic() - start:.1f} s wall")
    return status


if __name__ == "__main__":
    sys.exit(main())
