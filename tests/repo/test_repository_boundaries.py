"""Boundaries of the object repository: exact integers, literal name patterns, keys, damaged
databases (SQLite and PostgreSQL where a server is available)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ltpda_py as lp
from ltpda_py.repo import Repository, RepositoryError


def _white(seed: int, name: str | None = None) -> lp.TimeSeries:
    return lp.noise.white(fs=1.0, nsecs=4, sigma=1.0, seed=seed, name=name or f"s{seed}")


def _names(entries) -> list[str]:
    return sorted(e.name for e in entries)


def _files(repo: Repository) -> list[Path]:
    return sorted((repo.root / "objects").rglob("*.nc"))


# --- 1. integer parameters are matched exactly ------------------------------------------------
def test_integers_beyond_float_precision_match_exactly(tmp_path, db_url):
    repo = Repository(tmp_path / "r", url=db_url)
    repo.submit_many([_white(2**53), _white(2**53 + 1), _white(2**63 + 1), _white(2**63 + 2)])
    seed = lambda v: _names(repo.search(op="noise.white", params={"seed": v}))  # noqa: E731
    assert seed(2**53) == ["s9007199254740992"]
    assert seed(2**53 + 1) == ["s9007199254740993"]
    assert seed(2**63 + 2) == ["s9223372036854775810"]
    assert seed(np.uint64(2**63 + 1)) == ["s9223372036854775809"]  # any integral type
    assert seed(2**53 + 2) == []
    # numbers compare numerically: a float equal to an integer finds it, and only it
    assert seed(float(2**53)) == ["s9007199254740992"]
    assert seed(float(2**63)) == []  # 2**63 itself was not stored; 2**63 + 1 is not 2.0**63


def test_huge_integer_is_stored_exactly_and_searchable(tmp_path, db_url):
    repo = Repository(tmp_path / "r", url=db_url)
    e = repo.submit(_white(10**400, name="huge"))
    repo.submit(_white(10**400 + 1, name="huge+1"))
    assert _names(repo.search(params={"seed": 10**400})) == ["huge"]
    assert _names(repo.search(params={"seed": 10**400 + 1})) == ["huge+1"]
    assert repo.search(params={"seed": 10**400 - 1}) == []
    assert repo.get(e.id).name == "huge"
    assert len(_files(repo)) == 2


def test_failed_submit_leaves_no_file(tmp_path, db_url, monkeypatch):
    repo = Repository(tmp_path / "r", url=db_url)
    kept = repo.submit(_white(1, name="kept"))

    def broken(*_args, **_kwargs):
        raise RuntimeError("index failure")

    monkeypatch.setattr(Repository, "_insert", broken)
    with pytest.raises(RuntimeError, match="index failure"):
        repo.submit_many([_white(2), _white(3)])
    monkeypatch.undo()
    assert _files(repo) == [repo.root / kept.path] and len(repo) == 1
    assert repo.get(kept.id).name == "kept"


@pytest.fixture(scope="module")
def shared_repo():
    with tempfile.TemporaryDirectory() as d, Repository(d) as repo:
        yield repo


BOUNDARY = st.sampled_from([2**31, 2**32, 2**53, 2**63, 2**64]).flatmap(
    lambda b: st.integers(min_value=b - 3, max_value=b + 3))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(v=st.one_of(st.integers(min_value=0, max_value=2**200), BOUNDARY))
def test_integer_search_is_exact_hypothesis(shared_repo, v):
    shared_repo.submit_many([_white(v), _white(v + 1)])
    assert _names(shared_repo.search(op="noise.white", params={"seed": v})) == [f"s{v}"]
    assert _names(shared_repo.search(op="noise.white", params={"seed": v + 1})) == [f"s{v + 1}"]


def _downgrade_to_version_1(repo: Repository) -> None:
    """Make ``repo``'s database what version 1 wrote: no value_int, integers as rounded floats."""
    import sqlalchemy as sa

    with repo.engine.begin() as conn:
        conn.execute(sa.text("UPDATE ltpda_node_params SET value_num = CAST(value_int AS FLOAT) "
                             "WHERE value_int IS NOT NULL"))
        conn.execute(sa.text("DROP INDEX ix_ltpda_node_params_key_int"))
        conn.execute(sa.text("ALTER TABLE ltpda_node_params DROP COLUMN value_int"))
        conn.execute(sa.text("DROP TABLE ltpda_schema"))
    repo.close()


def test_database_of_version_1_is_upgraded(tmp_path, db_url):
    repo = Repository(tmp_path / "r", url=db_url)
    repo.submit_many([_white(2**53), _white(2**53 + 1), _white(7)])
    _downgrade_to_version_1(repo)
    with Repository(tmp_path / "r", url=db_url) as again:
        seed = lambda v: _names(again.search(op="noise.white", params={"seed": v}))  # noqa: E731
        assert seed(2**53) == ["s9007199254740992"] and seed(2**53 + 1) == ["s9007199254740993"]
        assert seed(7) == ["s7"]
        again.submit(_white(2**53 + 3))
        assert seed(2**53 + 3) == ["s9007199254740995"]
    with Repository(tmp_path / "r", url=db_url) as third:  # upgraded once; opens as it is
        assert len(third) == 4


def test_database_of_a_newer_version_is_refused(tmp_path, db_url):
    import sqlalchemy as sa

    repo = Repository(tmp_path / "r", url=db_url)
    with repo.engine.begin() as conn:
        conn.execute(sa.text("UPDATE ltpda_schema SET value = '99' WHERE key = 'version'"))
    repo.close()
    with pytest.raises(RepositoryError, match="schema version 99"):
        Repository(tmp_path / "r", url=db_url)


# --- 2. name patterns: only * is a wildcard, case-sensitive on both back ends -----------------
NAMES = ["run_1", "runX1", "RUN_2", "50%_a", "50xyz_a", "a\\b", "a[1]x", "a?c", "abc", "Ünï"]


@pytest.mark.parametrize("pattern, expected", [
    ("run_*", ["run_1"]),
    ("50%*", ["50%_a"]),
    ("RUN*", ["RUN_2"]),
    ("run*", ["runX1", "run_1"]),
    ("a\\*", ["a\\b"]),
    ("a[1]*", ["a[1]x"]),
    ("a?*", ["a?c"]),
    ("*_*", ["50%_a", "50xyz_a", "RUN_2", "run_1"]),
    ("*1", ["runX1", "run_1"]),
    ("ünï*", []),
    ("Ünï*", ["Ünï"]),
    ("run_", []),  # no * : exact
])
def test_name_pattern_is_literal_except_star(tmp_path, db_url, pattern, expected):
    repo = Repository(tmp_path / "r", url=db_url)
    repo.submit_many([lp.TimeSeries(np.arange(3.0), fs=1.0, name=n) for n in NAMES])
    assert _names(repo.search(name=pattern)) == sorted(expected)


# --- 3. keys --------------------------------------------------------------------------------
def test_odd_keys_give_repository_error_naming_key(tmp_path, db_url):
    repo = Repository(tmp_path / "r", url=db_url)
    repo.submit(lp.Constant(1.0, name="x"))
    for key in ("²", "٣", str(2**64), str(2**31), "9" * 5000, 2**64, 2**31, -1, 0, "", " 1"):
        with pytest.raises(RepositoryError, match="^key: no stored object"):
            repo.entry(key)
    for key in (True, None, 1.0, b"1"):
        with pytest.raises(RepositoryError, match="^key: expected an entry id"):
            repo.get(key)


def test_digit_keys_fall_back_to_name_and_history_prefix(tmp_path, db_url):
    repo = Repository(tmp_path / "r", url=db_url)
    first = repo.submit(lp.Constant(1.0, name="x"))
    seven = repo.submit(lp.Constant(2.0, name="7"))
    one = repo.submit(lp.Constant(3.0, name="1"))
    assert repo.get("1").name == "x" and repo.entry(1).id == first.id  # an id wins over a name
    assert repo.get("7").name == "7" and repo.entry("7").id == seven.id  # no entry 7: the name
    assert [e.id for e in repo.search(name="1")] == [one.id]
    obj = next(o for o in (_white(s) for s in range(5000)) if o.history.node.id[:8].isdigit())
    e = repo.submit(obj)
    assert repo.get(obj.history.node.id[:8]).name == obj.name
    assert repo.entry(obj.history.node.id[:8]).id == e.id


# --- 4. damaged database files ----------------------------------------------------------------
def _sqlite_repo(tmp_path: Path) -> Path:
    root = tmp_path / "r"
    with Repository(root) as repo:
        repo.submit_many([lp.TimeSeries(np.arange(5.0) + i, fs=1.0, name=f"o{i}") for i in range(30)])
    for ext in ("-wal", "-shm"):
        (root / f"repository.sqlite{ext}").unlink(missing_ok=True)
    return root


@pytest.mark.parametrize("damage", ["garbage", "truncated_half", "truncated_100", "zero_from_page2"])
def test_damaged_sqlite_database_is_repository_error(tmp_path, damage):
    root = _sqlite_repo(tmp_path)
    db = root / "repository.sqlite"
    good = db.read_bytes()
    db.write_bytes({"garbage": b"this is not sqlite" * 100, "truncated_half": good[:len(good) // 2],
                    "truncated_100": good[:100],
                    "zero_from_page2": good[:4096] + b"\0" * (len(good) - 4096)}[damage])
    with pytest.raises(RepositoryError, match=f"database {db.resolve()} is damaged"):
        Repository(root)


def test_database_damaged_after_opening_is_repository_error(tmp_path):
    root = _sqlite_repo(tmp_path)
    repo = Repository(root)
    repo.engine.dispose()
    (root / "repository.sqlite").write_bytes(b"\0garbage" * 1000)
    with pytest.raises(RepositoryError, match="is damaged or not an SQLite database"):
        repo.search(name="o1")
    repo.close()
