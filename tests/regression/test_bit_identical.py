"""Refactors change no result: fingerprints match those stored before the module split (issue 10)."""

from __future__ import annotations

import json

import pytest

from .snapshot import REF, fingerprints


@pytest.fixture(scope="module")
def current():
    return fingerprints()


@pytest.mark.slow
def test_fingerprints_bit_identical(current):
    stored = json.loads(REF.read_text())
    assert set(stored) <= set(current)
    diff = {k: (stored[k], current[k]) for k in stored if stored[k] != current[k]}
    assert not diff, f"results changed: {sorted(diff)}"
