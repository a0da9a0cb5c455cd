"""Parameter sweeps and Monte-Carlo studies of pipelines.

A sweep runs one pipeline for many settings — a grid (every combination of the values given
per key) or ``samples`` seeded draws from distributions — on an executor (serial, or Dask for
parallel members). Each member is an ordinary pipeline run: its results are saved with their
history in ``out/member_NNNN/results.nc``. The sweep itself is an analysis object with history:
:func:`sweep_table`, a registered operation whose inputs are the members' chosen scalar results
(so its history reaches every member's full history) and whose parameters are the members'
settings; it returns a Collection of columns (``member``, one per varied setting, one per
result key), saved as ``out/sweep.nc``. ``ltpda replay out/sweep.nc`` re-creates the whole
study from that file alone.

Settings with dotted keys address nested dictionaries of a pipeline parameter:
``optics.eps_eh=0.04`` sets ``optics={"eps_eh": 0.04}``.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core.collection import Collection
from ..core.constant import Constant
from ..core.errors import ShapeError, UnitError
from ..core.progress import get_logger
from ..core.registry import operation
from ..core.units import unit_str
from ..io.netcdf import save
from .cache import ResultCache
from .executor import Executor, get_executor
from .transport import from_payload, to_payload

__all__ = ["Distribution", "member_settings", "spread_figure", "sweep", "sweep_table"]

log = get_logger("sweep")

_DISTRIBUTIONS = ("normal", "uniform", "lognormal")


@dataclass(frozen=True)
class Distribution:
    """A distribution to draw one setting from: ``normal(mean, sigma)``, ``uniform(low, high)``,
    ``lognormal(median, sigma_ln)``; ``Distribution.parse("normal:1e-5:2e-6")``."""

    kind: str
    a: float
    b: float

    def __post_init__(self) -> None:
        if self.kind not in _DISTRIBUTIONS:
            raise ValueError(f"distribution: expected one of {_DISTRIBUTIONS}, got {self.kind!r}")
        for label, v in (("a", self.a), ("b", self.b)):
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise ValueError(f"distribution {self.kind}: parameter {label} must be a number, got {v!r}")
        if not (np.isfinite(self.a) and np.isfinite(self.b)):
            raise ValueError(f"distribution {self.kind}: parameters must be finite, got {self.a}, {self.b}")
        if self.kind in ("normal", "lognormal") and self.b <= 0:
            raise ValueError(f"distribution {self.kind}: the width must be > 0, got {self.b}")
        if self.kind == "uniform" and not self.b > self.a:
            raise ValueError(f"distribution uniform: need low < high, got {self.a}, {self.b}")
        if self.kind == "uniform" and not math.isfinite(float(self.b) - float(self.a)):
            raise ValueError(f"distribution uniform: the range {self.a} .. {self.b} is wider than a float holds")
        if self.kind == "lognormal" and self.a <= 0:
            raise ValueError(f"distribution lognormal: the median must be > 0, got {self.a}")

    @classmethod
    def parse(cls, text: str) -> Distribution:
        """``"kind:a:b"`` → Distribution."""
        parts = text.split(":")
        if len(parts) != 3:
            raise ValueError(f"distribution: expected KIND:A:B (e.g. normal:1e-5:2e-6), got {text!r}")
        try:
            return cls(parts[0], float(parts[1]), float(parts[2]))
        except ValueError as exc:
            raise ValueError(f"distribution {text!r}: {exc}") from None

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` draws."""
        if self.kind == "normal":
            return rng.normal(self.a, self.b, n)
        if self.kind == "uniform":
            return rng.uniform(self.a, self.b, n)
        return self.a * np.exp(rng.normal(0.0, self.b, n))


def _nest(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Dotted keys as nested dicts, on deep copies of the values (a member never shares a dict
    with another member or with the caller). A dotted key may change an entry of a dict given
    before it (``opts`` then ``opts.offset``); a key given after dotted keys below it, which
    would replace what they set, is refused."""
    out: dict[str, Any] = {}
    made: set[tuple[str, ...]] = set()  # dicts made for dotted keys
    for key, value in flat.items():
        parts = key.split(".")
        d = out
        for i, p in enumerate(parts[:-1]):
            if p not in d:
                d[p] = {}
                made.add(tuple(parts[: i + 1]))
            d = d[p]
            if not isinstance(d, dict):
                raise ValueError(f"setting {key!r}: {p!r} is set to a value and used as a dictionary")
        if tuple(parts) in made:
            raise ValueError(f"setting {key!r} comes after settings of its entries ({key}.…), which it would "
                             "replace; give it first")
        d[parts[-1]] = copy.deepcopy(value)
    return out


def member_settings(grid: Mapping[str, Sequence[Any]] | None = None, samples: int | None = None,
                    seed: int | None = None, vary: Mapping[str, Distribution | str] | None = None) -> list[dict]:
    """The flat settings of every member (dotted keys), in member order.

    Exactly one of ``grid`` (every combination, last key fastest) and ``samples`` (with
    ``vary`` and a ``seed``) must be given.
    """
    if (grid is None) == (samples is None):
        raise ValueError("sweep: give either grid= or samples= (with vary= and seed=)")
    if grid is not None and (seed is not None or vary):
        raise ValueError("sweep: seed= and vary= belong to a Monte-Carlo sweep (samples=), not to a grid")
    if grid is not None:
        if not grid or any(not isinstance(v, Sequence) or isinstance(v, str) or not len(v) for v in grid.values()):
            raise ValueError("grid: expected {key: [value, ...]} with at least one value per key")
        keys = list(grid)
        return [dict(zip(keys, combo)) for combo in itertools.product(*(grid[k] for k in keys))]
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ValueError(f"samples: expected a positive integer, got {samples!r}")
    if seed is None or not vary:
        raise ValueError("samples: a Monte-Carlo sweep needs seed= and vary={key: distribution}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(seed)
    dists = {k: Distribution.parse(v) if isinstance(v, str) else v for k, v in vary.items()}
    draws = {k: d.draw(rng, samples) for k, d in dists.items()}
    return [{k: float(draws[k][i]) for k in dists} for i in range(samples)]


def _merge(base: Mapping[str, Any], nested: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(dict(base))
    for k, v in nested.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _run_member(task: dict[str, Any]) -> dict[str, Any]:
    """Executor task: run one member's pipeline, save it (and submit it); returns its summary and
    its scalar results as payloads (so the driver need not read the member's file again)."""
    from ..pipeline import run_pipeline

    store = ResultCache(*task["cache"]) if task["cache"] else None
    out = run_pipeline(task["pipeline"], task["settings"], task["outdir"], store=store, figures=task["figures"])
    results = out["results"]
    wanted = task["keys"] if task["keys"] is not None else [
        k for k, o in results.items() if isinstance(o, Constant) and np.asarray(o.value).size == 1]
    payloads = {k: to_payload(results[k]) for k in wanted if k in results}
    if task["repository"] is not None:
        from ..repo import Repository  # here: the repository needs the optional sqlalchemy

        root, url, experiment, member = task["repository"]
        names = task["submit"] if task["submit"] is not None else list(results.names)
        with Repository(root, url=url) as repo:
            repo.submit_many([results[k] for k in names if k in results], experiment=experiment,
                             keywords=["sweep", member],
                             description=json.dumps(task["flat"], sort_keys=True, default=float))
    return {"file": str(out["file"]), "summary": json.loads(json.dumps(out["summary"], default=float)),
            "payloads": payloads, "cache": None if store is None else {
                "run": "hit" if store.run_hits else "miss", "hits": store.hits, "misses": store.misses}}


@operation("exec.sweep_table", 1, public_path="lp.exec.sweep_table", multi_output=True)
def sweep_table(objects: list, parameters: list, keys: list, name: str = "sweep", description: str = "") -> Collection:
    """The table of a sweep as a Collection of columns, one value per member.

    Parameters
    ----------
    objects : list of Constant
        The members' scalar results, member-major: ``objects[i * len(keys) + j]`` is result
        ``keys[j]`` of member ``i``.
    parameters : list of dict
        Each member's (flat, dotted-key) settings.
    keys : list of str
        Names of the result columns.

    Returns
    -------
    Collection
        ``member`` (index), one Constant per setting key (dimensionless numbers as given) and
        one per result key (in the results' units, which must agree across members).
    """
    n = len(parameters)
    if len(objects) != n * len(keys):
        raise ShapeError(f"objects: expected {n} members × {len(keys)} keys = {n * len(keys)} objects, "
                         f"got {len(objects)}")
    cols: list[Constant] = [Constant._make(value=_frozen(np.arange(n, dtype=float)), dy=None,
                                           units=_dimensionless(), name="member", description="member index")]
    for key in sorted({k for p in parameters for k in p}):
        vals = [p.get(key) for p in parameters]
        if all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals):
            cols.append(Constant._make(value=_frozen(_setting_column(key, vals)), dy=None, units=_dimensionless(),
                                       name=key, description="setting"))
    for j, key in enumerate(keys):
        column = [objects[i * len(keys) + j] for i in range(n)]
        units = {unit_str(getattr(c, "units", None)) for c in column}
        if len(units) != 1:
            raise UnitError(f"objects: result {key!r} has different units across members: {sorted(units)}")
        try:
            vals = np.array([float(c) for c in column])
        except (TypeError, ValueError):
            raise ShapeError(f"objects: result {key!r} must be a scalar Constant in every member") from None
        dy = [c.dy for c in column]
        cols.append(Constant._make(value=_frozen(vals), units=column[0].units, name=key, description="result",
                                   dy=None if any(d is None for d in dy) else _frozen(
                                       np.array([float(np.asarray(d).reshape(())) for d in dy]))))
    from ..core.collection import make_collection

    return make_collection(cols, name=name, description=description)


def _setting_column(key: str, vals: list) -> np.ndarray:
    """A setting's values as a column: float64 where that is exact (every value a float, or an
    integer within 2**53), int64 for integers beyond it; larger integers are refused."""
    if all(isinstance(v, float) or abs(v) <= 2**53 for v in vals):
        return np.array(vals, dtype=float)
    if all(isinstance(v, int) and -(2**63) <= v < 2**63 for v in vals):
        return np.array(vals, dtype=np.int64)
    raise ShapeError(f"parameters: setting {key!r} mixes floats with integers beyond 2**53, or holds integers "
                     "beyond int64; a table column cannot hold them exactly")


def spread_figure(table: Collection, keys: Sequence[str], path: Path) -> Path:
    """Histogram of each result column of a sweep table (the spread over the members)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [k for k in keys if k in table]
    fig, axes = plt.subplots(1, max(1, len(keys)), figsize=(4.2 * max(1, len(keys)), 3.4), squeeze=False)
    for ax, key in zip(axes[0], keys):
        v = np.asarray(table[key].value, dtype=float)
        ax.hist(v, bins=max(5, min(30, v.size // 3)), color="#457b9d")
        ax.axvline(v.mean(), color="k", lw=1)
        sd = v.std(ddof=1) if v.size > 1 else 0.0
        ax.set(title=f"{key}: mean {v.mean():.4g}, sd {sd:.2g}", xlabel=f"{key} [{table[key].units}]",
               ylabel="members")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _dimensionless() -> Any:
    import astropy.units as u

    return u.dimensionless_unscaled


def sweep(pipeline: str | Path, *, grid: Mapping[str, Sequence[Any]] | None = None, samples: int | None = None,
          seed: int | None = None, vary: Mapping[str, Distribution | str] | None = None,
          base: Mapping[str, Any] | None = None, keys: Sequence[str] | None = None, out: str | Path = "sweep",
          executor: Executor | str | None = None, cache: ResultCache | str | Path | None = None,
          repository: Any = None, submit: Sequence[str] | None = None, plot: bool = True,
          member_figures: bool = True, name: str = "sweep") -> Collection:
    """Run a pipeline for every member of a grid or of a seeded Monte-Carlo sample.

    Parameters
    ----------
    pipeline : str or Path
        The pipeline file (its ``run(**params)``).
    grid, samples, seed, vary
        The members: see :func:`member_settings`.
    base : dict, optional
        Settings shared by every member (dotted keys allowed), e.g. ``{"mesh": 0.024}``.
    keys : list of str, optional
        Scalar Constant results to tabulate (default: every scalar Constant of member 0).
    out : str or Path
        Output folder: ``member_NNNN/`` per member and ``sweep.nc`` (the table, with history).
    executor : Executor, "serial" or "dask"
        Where members run (default serial); results are the same bits either way.
    repository : Repository, optional
        Submit every member's results to this :class:`ltpda_py.repo.Repository`, with the
        sweep's name as experiment, keywords ``sweep`` and ``member_NNNN``, and the member's
        settings in the description (so members are found by their parameters:
        ``repo.search(op=..., params={...})`` or ``nodes=[...]``). Each member submits its
        own results where it runs (on a Dask worker too: the repository's folder and database
        must be reachable from there).
    submit : list of str, optional
        Names of the member results to submit (default: all of them).
    plot : bool
        Write ``out/sweep_spread.png``: a histogram of each result column over the members.
    member_figures : bool
        Let every member write the pipeline's figures into its folder (default True).
    cache : ResultCache, str or Path, optional
        Result-cache folder shared by the members. Each member run is kept whole (its results
        file, indexed by the member's full specification: pipeline and library code, versions,
        settings), so a second run of the same sweep reads every member's verified results
        instead of running it; a member that is not there runs with the node-level cache
        (results that took at least the cache's ``min_seconds``). ``out/sweep.json`` lists for
        each member whether the run came from the cache (``"run": "hit"``) and its node hits
        and misses.

    Returns
    -------
    Collection
        The sweep table (see :func:`sweep_table`), also saved as ``out/sweep.nc``.
    """
    if isinstance(keys, str):
        raise ValueError(f"keys: expected a list of result names, got the string {keys!r} (write [{keys!r}])")
    flat = member_settings(grid, samples, seed, vary)
    for key in {k for s in flat for k in s}:  # refused now, not after every member has run
        _setting_column(key, [s[key] for s in flat if isinstance(s.get(key), int | float)
                              and not isinstance(s.get(key), bool)])
    if keys is not None:
        clash = sorted(set(keys) & ({"member"} | {k for s in flat for k in s}))
        if clash:
            raise ValueError(f"keys: {clash} name both a setting (or the member column) and a result")
    base_nested = _nest(base or {})
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if cache is not None and not isinstance(cache, ResultCache):
        cache = ResultCache(cache)
    spec = (str(cache.root.resolve()), cache.max_bytes, cache.min_seconds, cache.runs) if cache is not None else None
    repo_spec = None if repository is None else (str(Path(repository.root).resolve()), repository.url)
    tasks = [{"pipeline": str(Path(pipeline).resolve()), "settings": _merge(base_nested, _nest(s)), "flat": s,
              "outdir": str(out / f"member_{i:04d}"), "cache": spec, "keys": None if keys is None else list(keys),
              "figures": bool(member_figures), "submit": None if submit is None else list(submit),
              "repository": None if repo_spec is None else (*repo_spec, name, f"member_{i:04d}")}
             for i, s in enumerate(flat)]
    ex = get_executor(executor)
    try:
        log.info("sweep: %d members of %s on %r", len(tasks), pipeline, ex)
        runs = ex.map(_run_member, tasks)
    finally:
        if ex is not executor:
            ex.close()
    members = [{k: from_payload(v) for k, v in r["payloads"].items()} for r in runs]
    if keys is None:
        keys = list(members[0])
    missing = [(i, k) for i, m in enumerate(members) for k in keys if k not in m]
    if missing:
        raise ShapeError(f"keys: member {missing[0][0]} has no result {missing[0][1]!r}")
    objects = [m[k] for m in members for k in keys]
    table = sweep_table(objects, [dict(s) for s in flat], list(keys), name=name,
                        description=f"sweep of {Path(pipeline).name}: {len(flat)} members")
    save(table, out / "sweep.nc")
    if plot:
        spread_figure(table, list(keys), out / "sweep_spread.png")
    (out / "sweep.json").write_text(json.dumps(
        {"pipeline": str(pipeline), "members": [{"settings": s, "file": r["file"], "summary": r["summary"],
                                                 "cache": r["cache"]} for s, r in zip(flat, runs)]},
        indent=1, default=float))
    return table
