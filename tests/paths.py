"""The repository's folders, built from this file: the tests pass from any working folder."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = ROOT / "problems"
NOTEBOOKS = ROOT / "notebooks"
