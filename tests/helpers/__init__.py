"""What the tests share besides fixtures: the checkout's paths and the docs' page runner."""

from __future__ import annotations

from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]
ROOT = TESTS.parent  # the source checkout
INTEROP = TESTS / "interop"  # foreign hosts, engines and readers
DATA = TESTS / "data"  # scenario files
TEST_FMUS = TESTS / "fmus"  # the sources of test-only FMUs
