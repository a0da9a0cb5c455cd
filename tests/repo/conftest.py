"""Repository back ends: SQLite always; PostgreSQL when .ci/run started one (LTPDA_TEST_PG_URL)."""

from __future__ import annotations

import os

import pytest

pytest.importorskip("sqlalchemy", reason="the repository needs the 'repo' extra")

BACKENDS = ["sqlite", "postgresql"]


@pytest.fixture(params=BACKENDS)
def db_url(request, tmp_path):
    if request.param == "sqlite":
        return None  # the default: SQLite inside the repository folder
    url = os.environ.get("LTPDA_TEST_PG_URL")
    if not url:
        if os.environ.get("CI"):
            pytest.fail("CI must run the PostgreSQL tests: .ci/run sets LTPDA_TEST_PG_URL")
        pytest.skip("no PostgreSQL server (bash .ci/postgres.sh start DIR, then set LTPDA_TEST_PG_URL)")
    import sqlalchemy as sa

    from ltpda_py.repo import schema

    engine = sa.create_engine(url)
    schema.metadata.drop_all(engine)
    engine.dispose()
    return url
