"""The repository tracks sources, not what a build, a test or a command writes."""

from __future__ import annotations

import fnmatch
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BUILD_OUTPUTS = ("*.fmu", "*.mcap", "*.so", "*.o", "*.pyc", "*.egg-info/*", "build/*", "dist/*")
IMAGES_KEPT = "docs/images/*.png"  # the README's figures, drawn once and kept on purpose


def _tracked() -> list[str]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    done = subprocess.run(["git", "-C", str(ROOT), "ls-files"], capture_output=True, text=True,
                          check=True)
    return done.stdout.splitlines()


def test_no_build_output_is_tracked():
    tracked = _tracked()
    assert [f for f in tracked if any(fnmatch.fnmatch(f, p) for p in BUILD_OUTPUTS)] == []
    assert [f for f in tracked if f.endswith(".png") and not fnmatch.fnmatch(f, IMAGES_KEPT)] == []
