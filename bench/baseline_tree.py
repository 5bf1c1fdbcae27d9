"""A baseline tree for the benches: a git revision extracted, and measurements in fresh
processes on either tree.

The benches state their speed as a ratio against a baseline measured in the same run
(docs/performance.md). :func:`extract_tree` writes the package of a revision into a
directory with ``git archive`` (the work tree is not touched); :func:`run_json` runs a
Python command with that tree (or this one) first on ``PYTHONPATH`` and returns the JSON
object of its last stdout line.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_PATHS = ('hpcfoul_ros', 'config')


def extract_tree(rev: str, dest: Path, paths: tuple[str, ...] = PACKAGE_PATHS) -> Path:
    """Write ``paths`` of revision ``rev`` of this repository into ``dest``; return it."""
    dest.mkdir(parents=True, exist_ok=True)
    tar = subprocess.run(['git', '-C', str(ROOT), 'archive', rev, *paths],
                         capture_output=True, check=True).stdout
    subprocess.run(['tar', '-x', '-C', str(dest)], input=tar, check=True)
    return dest


def commit_of(rev: str) -> str:
    """The abbreviated commit hash ``rev`` names."""
    return subprocess.run(['git', '-C', str(ROOT), 'rev-parse', '--short', rev],
                          capture_output=True, check=True, text=True).stdout.strip()


def run_json(tree: Path, argv: list[str], env: dict[str, str] | None = None) -> dict[str, Any]:
    """Run ``python ARGV`` in a fresh process with ``tree`` on ``PYTHONPATH``; the JSON
    object of its last stdout line (SystemExit with its stderr tail if it fails)."""
    run_env = {**os.environ, **(env or {}), 'PYTHONPATH': str(tree)}
    out = subprocess.run([sys.executable, *argv], env=run_env, capture_output=True, text=True,
                         check=False, cwd=tree)
    if out.returncode != 0:
        raise SystemExit(f'{tree}: {argv[:2]} failed ({out.returncode}):\n{out.stderr[-2000:]}')
    return json.loads(out.stdout.strip().splitlines()[-1])
