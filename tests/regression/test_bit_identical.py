"""Refactors change no result: fingerprints match those stored before the module split (issue 10)."""

from __future__ import annotations

import pytest

from tests import numeric_platform

from .snapshot import fingerprints, reference_file, stored_fingerprints


@pytest.fixture(scope="module")
def current():
    if stored_fingerprints() is None:
        pytest.skip(f"no fingerprint record for the numeric platform {numeric_platform.key()!r} "
                    f"(write {reference_file()} with `python -m tests.regression.snapshot --write` from a "
                    "commit whose results match another platform's record there)")
    return fingerprints()


@pytest.mark.slow
def test_fingerprints_bit_identical(current):
    stored = stored_fingerprints()
    assert set(stored) <= set(current)
    diff = {k: (stored[k], current[k]) for k in stored if stored[k] != current[k]}
    assert not diff, f"results changed: {sorted(diff)}"
