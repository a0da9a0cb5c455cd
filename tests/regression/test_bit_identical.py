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
    # a record may hold a subset of a result's fingerprints (snapshot.py): compare those
    now = {k: ({sk: current[k].get(sk) for sk in stored[k]} if isinstance(stored[k], dict) else current[k])
           for k in stored}
    diff = {k: (stored[k], now[k]) for k in stored if stored[k] != now[k]}
    assert not diff, f"results changed: {sorted(diff)}"
