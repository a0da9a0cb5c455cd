"""The ``ltpda`` command: run, replay, script, history, info.

Examples
--------
::

    ltpda run pipelines/eh1_heater_experiment.py --set amplitude=0.02 --out out/
    ltpda replay out/results.nc            # exit 0 only if every object replays
    ltpda script out/results.nc --object F_x > rebuild_F_x.py
    ltpda history out/results.nc --object F_x --format dot > F_x.dot
    ltpda info out/results.nc
    ltpda compile                          # numba kernels ahead of time, in parallel

Any failure ends with a one-line message ``ltpda <command>: error: ...`` on stderr and exit
status 2 (130 when interrupted); ``--debug`` (anywhere on the command line) shows the traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

__all__ = ["main"]


class CliError(Exception):
    """A usage error of a command: printed as ``ltpda <command>: error: ...``, exit status 2."""


def _objects(obj: Any, prefix: str = "") -> list[tuple[str, Any]]:
    """Flatten a loaded object into (path, object) pairs, members first, then the collection."""
    from .core.collection import Collection

    if isinstance(obj, Collection):
        out: list[tuple[str, Any]] = []
        for key, member in obj.items():
            out.extend(_objects(member, f"{prefix}{key}/"))
        return out
    return [(prefix.rstrip("/") or obj.name, obj)]


def _pick(obj: Any, name: str | None) -> Any:
    """The object ``name`` selects: a member path (``a/b``: member ``b`` of collection ``a``) or
    a top-level member's own key; refused where the two name different objects."""
    from .core.collection import Collection

    if name is None:
        return obj
    found = [o for path, o in _objects(obj) if path == name]
    if isinstance(obj, Collection) and name in obj and all(o is not obj[name] for o in found):
        found.append(obj[name])
    if len(found) == 1:
        return found[0]
    paths = [path for path, _ in _objects(obj)]
    if found:
        raise CliError(f"--object {name!r} names {len(found)} different objects (a member key with '/' and "
                       f"a member path); rename one, or load the file in Python")
    raise CliError(f"no object {name!r} in the file; objects: {', '.join(paths)}")


def cmd_run(args: argparse.Namespace) -> int:
    from .exec.deferred import deferring
    from .exec.precompile import precompiled
    from .pipeline import declared_kernels, parse_settings, run_pipeline

    settings = parse_settings(args.set or [])
    store = None
    if args.cache:
        from .exec.cache import ResultCache

        store = ResultCache(args.cache)
    with deferring(), precompiled(declared_kernels(args.pipeline) if Path(args.pipeline).is_file() else ()):
        out = run_pipeline(args.pipeline, settings, args.out, store=store)
    if store is not None:
        if store.run_hits:
            print(f"cache {args.cache}: the results of an identical earlier run were read (verified)")
        else:
            print(f"cache {args.cache}: {store.hits} results read, {store.misses} computed")
    print(f"saved {len(out['results'])} objects with history to {out['file']}")
    for fig in out["figures"]:
        print(f"figure: {fig}")
    if out["summary"]:
        print(json.dumps(out["summary"], indent=2, default=float))
    return 0


def cmd_compile(args: argparse.Namespace) -> int:
    """Compile the numba kernels of the named groups (default: all) into numba's disk cache."""
    from .exec.precompile import GROUPS, compile_groups, resolve

    groups = args.groups or list(GROUPS)
    if args.list:
        for g in groups:
            print(f"{g}: {', '.join(k.name for k in resolve([g]))}")
        return 0
    job = compile_groups(groups, workers=args.workers)
    for r in job.results:
        state = r.get("error") or ("from the cache" if r["cached"] else "compiled")
        print(f"{r['kernel']:<45} {r.get('seconds', float('nan')):7.2f} s  {state}")
    print(job.summary() if job.kernels else f"all kernels of {', '.join(groups)} already compiled")
    return 1 if any("error" in r for r in job.results) else 0


def cmd_cache(args: argparse.Namespace) -> int:
    """``ltpda cache``: the machine-local caches (where, how large); ``--clear`` empties them."""
    from .exec.caches import CACHES, clear, report

    names = list(CACHES) if "all" in (args.clear or []) else (args.clear or [])
    freed = {n: clear(n) for n in names}
    rows = [report(n) for n in CACHES]
    if args.json:
        print(json.dumps([{"name": r.name, "folder": str(r.folder) if r.folder else None, "files": r.files,
                           "bytes": r.nbytes, "limit": r.limit, "what": r.what,
                           **({"cleared_files": freed[r.name][0], "cleared_bytes": freed[r.name][1]}
                              if r.name in freed else {})} for r in rows], indent=1))
        return 0
    for n, (files, nbytes) in freed.items():
        print(f"cleared {n}: {files} files, {nbytes / 1e6:.1f} MB")
    for r in rows:
        where = str(r.folder) if r.folder else "off"
        limit = f" (bound {r.limit / 2**30:.1f} GiB)" if r.limit else ""
        print(f"{r.name:<10} {r.nbytes / 1e6:9.1f} MB in {r.files:5d} files{limit}  {where}  - {r.what}")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from .exec.deferred import deferring

    with deferring():  # a kernel not compiled yet: its same-bits fallback, compiled in the background
        return _replay(args)


def _replay(args: argparse.Namespace) -> int:
    from .core.errors import LtpdaError
    from .core.replay import replay_many
    from .io.netcdf import load

    obj = load(args.file)
    pairs = _objects(obj)
    width = max([len(p) for p, _ in pairs] + [6])
    failures = 0
    print(f"{'object':<{width}}  {'node':<12}  result")
    try:
        if args.cache or args.executor != "serial" or args.scheduler:
            from .exec import ResultCache, replay_with

            outcomes = replay_with([o for _, o in pairs], rtol=args.rtol, atol=args.atol,
                                   cache=ResultCache(args.cache) if args.cache else None,
                                   executor="dask" if args.executor == "dask" or args.scheduler else None,
                                   max_elements=args.max_elements)
        else:
            outcomes = replay_many([o for _, o in pairs], rtol=args.rtol, atol=args.atol, rerecord=args.rerecord,
                                   max_elements=args.max_elements)
    except LtpdaError as exc:
        print(f"replay failed: {exc}")
        return 1
    for (path, _), (stored, _new, diff) in zip(pairs, outcomes):
        status = "ok (bit-identical)" if diff is None and args.rtol == 0 and args.atol == 0 else (
            "ok (within tolerance)" if diff is None else f"DIFFERS: {diff}")
        failures += diff is not None
        print(f"{path:<{width}}  {stored.history.node.id[:12]}  {status}")
    print(f"{len(pairs) - failures} of {len(pairs)} objects replayed")
    return 0 if failures == 0 else 1


def cmd_script(args: argparse.Namespace) -> int:
    from .io.netcdf import load

    obj = _pick(load(args.file), args.object)
    code = obj.history.to_script(name=obj.name or "result", blob_file=str(Path(args.file).resolve()))
    if args.output:
        Path(args.output).write_text(code)
    else:
        sys.stdout.write(code)
    return 0


def cmd_history(args: argparse.Namespace) -> int:
    import networkx as nx

    from .io.graph import to_dot, to_prov, write_graph
    from .io.netcdf import load

    obj = _pick(load(args.file), args.object)
    if args.format in ("png", "svg"):
        from .view.draw import show

        if not args.output:
            raise CliError(f"--format {args.format} needs --output FILE.{args.format}")
        out = Path(args.output)
        if out.suffix.lower() != f".{args.format}":
            raise CliError(f"--output {args.output!r} does not end in .{args.format} (the --format); "
                           f"give FILE.{args.format}")
        if out.is_dir():
            raise CliError(f"--output {args.output!r} is a folder; give FILE.{args.format}")
        show(obj).save(out)
        print(f"wrote {out}")
    elif args.output:
        write_graph(obj if args.format == "prov" else obj.history, args.output, args.format)
        print(f"wrote {args.output}")
    elif args.format == "dot":
        sys.stdout.write(to_dot(obj.history))
    elif args.format == "prov":
        print(json.dumps(to_prov(obj), indent=1))
    else:
        nx.write_graphml(obj.history.graph(), sys.stdout.buffer)
    return 0


def cmd_diff(args: argparse.Namespace) -> int:
    """Why two results differ: exit 0 when the histories are identical, 1 when they differ."""
    from .core.histdiff import diff
    from .io.netcdf import load

    a = _pick(load(args.a), args.object)
    b = _pick(load(args.b), args.object_b or args.object)
    d = diff(a, b)
    if args.json:
        print(json.dumps(d.to_dict(), indent=1, default=str))
    else:
        print(d)
    return 0 if d.identical else 1


def _repository(args: argparse.Namespace) -> Any:
    import os

    from .repo import Repository

    root = args.repo or os.environ.get("LTPDA_REPO")
    if not root:
        raise CliError("give --repo DIR (or set LTPDA_REPO)")
    return Repository(root, url=args.db or os.environ.get("LTPDA_REPO_URL"))


def _print_entries(entries: list[Any], as_json: bool) -> None:
    if as_json:
        print(json.dumps([e.to_dict() for e in entries], indent=1))
        return
    for e in entries:
        print(f"{e.id:>6}  {e.type:<16} {e.name:<28} [{e.units}] {e.experiment:<12} "
              f"{','.join(e.keywords):<16} {e.submitted:%Y-%m-%d %H:%M:%S}  hist={e.history_id[:12]}")


def cmd_repo(args: argparse.Namespace) -> int:
    """``ltpda repo submit | get | search | ls``."""
    repo = _repository(args)
    if args.repo_command == "submit":
        meta = {"experiment": args.experiment, "keywords": args.keywords or "", "author": args.author,
                "description": args.description}
        entries = [e for f in args.files for e in repo.submit_file(f, **meta)]
        _print_entries(entries, args.json)
    elif args.repo_command == "get":
        from .io.netcdf import save

        obj = repo.get(args.key)
        out = save(obj, args.output or f"{repo.entry(args.key).id}.nc")
        print(f"wrote {out}")
    elif args.repo_command == "search":
        params = {}
        for item in args.param or []:
            key, sep, value = item.partition("=")
            if not sep:
                raise CliError(f"--param expects KEY=VALUE, got {item!r}")
            params[key] = _param_value(value)
        entries = repo.search(type=args.type, name=args.name, op=args.op, params=params or None,
                              experiment=args.experiment, keyword=args.keyword, author=args.author,
                              derived_from=args.derived_from, limit=args.limit)
        _print_entries(entries, args.json)
    else:
        _print_entries(repo.ls(limit=args.limit), args.json)
    return 0


def _param_value(text: str) -> Any:
    """``--param`` value: a Python literal (``2``, ``0.5``, ``'2024'``, ``True``), else the
    text itself. Quote a string that looks like a number: ``--param "name='2024'"``."""
    import ast

    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError, MemoryError, RecursionError):
        return text
    return value if isinstance(value, (int, float, str, bool)) or value is None else text


def cmd_sweep(args: argparse.Namespace) -> int:
    """``ltpda sweep PIPELINE --grid k=v1,v2 | --samples N --seed S --vary k=dist:a:b --out DIR``."""
    import ast

    from .exec.executor import get_executor
    from .exec.sweep import sweep
    from .pipeline import parse_settings

    grid = None
    if args.grid:
        grid = {}
        for item in args.grid:
            key, sep, values = item.partition("=")
            if not sep or not values:
                raise CliError(f"--grid expects KEY=V1,V2,..., got {item!r}")
            if key in grid:
                raise CliError(f"--grid {key}: given twice; list every value in one --grid {key}=V1,V2,...")
            try:
                grid[key] = [ast.literal_eval(v.strip()) for v in values.split(",")]
            except (ValueError, SyntaxError):
                raise CliError(f"--grid {key}: values must be Python literals, got {values!r}") from None
    vary = {}
    for item in args.vary or []:
        key, sep, dist = item.partition("=")
        if not sep:
            raise CliError(f"--vary expects KEY=KIND:A:B, got {item!r}")
        if key in vary:
            raise CliError(f"--vary {key}: given twice")
        vary[key] = dist
    executor = get_executor(args.executor, args.scheduler)
    try:
        table = sweep(args.pipeline, grid=grid, samples=args.samples, seed=args.seed, vary=vary or None,
                      base=parse_settings(args.set or []), keys=args.keys.split(",") if args.keys else None,
                      out=args.out, executor=executor, cache=args.cache,
                      repository=_repository(args) if args.repo else None)
    finally:
        executor.close()
    print(f"{len(table['member'].value)} members; table saved to {Path(args.out) / 'sweep.nc'}, "
          f"spread plotted in {Path(args.out) / 'sweep_spread.png'}")
    for key in table.names:
        v = table[key].value
        print(f"  {key:<28} mean {v.mean():.6g}  std {v.std(ddof=1) if v.size > 1 else 0.0:.3g}  [{table[key].units}]")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    from .io.netcdf import load

    obj = load(args.file)
    pairs = _objects(obj)
    nodes = {n.id for _, o in pairs for n in o.history.nodes()}
    print(f"{args.file}: {len(pairs)} objects, {len(nodes)} history nodes")
    for path, o in pairs:
        print(f"  {path:<28} {type(o).__name__:<16} [{getattr(o, 'units', '')}] {o._summary()}  "
              f"op={o.history.op} node={o.history.id[:12]}")
    return 0


def cmd_convert(args: argparse.Namespace) -> int:
    """``ltpda convert IN.mat OUT.nc``: an LTPDA MAT-file as one of our netCDF files."""
    from .io.netcdf import save
    from .matfile import read_ltpda

    symbolic = json.loads(args.symbolic) if args.symbolic else None
    obj = read_ltpda(args.input, symbolic=symbolic)
    if isinstance(obj, (dict, list)):
        raise CliError(f"{args.input} holds only LTPDA plists (parameters), no analysis objects")
    save(obj, args.output)
    print(f"wrote {args.output}: {type(obj).__name__} {obj.name!r} from {args.input}")
    return 0


def cmd_info_any(args: argparse.Namespace) -> int:
    """``ltpda info``: LTPDA MAT-files (``.mat``) are described by :func:`ltpda_py.matfile.describe`."""
    if str(args.file).lower().endswith(".mat"):
        from .matfile import describe

        print(describe(args.file))
        return 0
    return cmd_info(args)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``ltpda`` command."""
    from . import __version__

    p = argparse.ArgumentParser(prog="ltpda", description="Traceable LTPDA-style analysis: run, replay, inspect.")
    p.add_argument("--version", action="version", version=f"ltpda_py {__version__}")
    p.add_argument("-v", "--verbose", action="count", default=0,
                   help="log progress messages (-v: info, -vv: debug)")
    p.add_argument("-q", "--quiet", action="store_true", help="only errors: no log messages, no progress bars")
    p.add_argument("--debug", action="store_true", help="show the full traceback of an error (any position)")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a pipeline and save its results with history")
    r.add_argument("pipeline")
    r.add_argument("--set", action="append", metavar="KEY=VALUE", help="pipeline parameter (repeatable)")
    r.add_argument("--out", default="out", help="output folder (default: out)")
    r.add_argument("--cache", metavar="DIR", help="result cache: read results computed before, keep new ones")
    r.set_defaults(func=cmd_run)
    cp = sub.add_parser("compile", help="compile the numba kernels ahead of time (in parallel processes)")
    cp.add_argument("groups", nargs="*", help="kernel groups (default: all; see --list)")
    cp.add_argument("--workers", type=int, help="worker processes (default: one per CPU; 1: in this process)")
    cp.add_argument("--list", action="store_true", help="list the groups and their kernels")
    cp.set_defaults(func=cmd_compile)
    ca = sub.add_parser("cache", help="the machine-local caches: where they are, their size; --clear")
    ca.add_argument("--clear", nargs="+", choices=["operators", "fused", "all"], metavar="NAME",
                    help="empty these caches: operators, fused or all")
    ca.add_argument("--json", action="store_true", help="machine-readable output")
    ca.set_defaults(func=cmd_cache)
    rp = sub.add_parser("replay", help="re-create every object of a file from its history and compare")
    rp.add_argument("file")
    rp.add_argument("--rtol", type=float, default=0.0)
    rp.add_argument("--atol", type=float, default=0.0)
    rp.add_argument("--rerecord", action="store_true",
                    help="re-run every node through the recording wrapper and require identical node ids")
    rp.add_argument("--cache", metavar="DIR", help="result cache: skip nodes computed before, keep new results")
    rp.add_argument("--executor", choices=["serial", "dask"], default="serial",
                    help="run independent branches of the history graph in parallel on Dask")
    rp.add_argument("--scheduler", help="Dask scheduler address (tcp://host:8786); default a local cluster")
    rp.add_argument("--max-elements", type=float, default=None,
                    help="refuse a node estimated to make more elements (default: LTPDA_REPLAY_MAX_ELEMENTS or 1e9)")
    rp.set_defaults(func=cmd_replay)
    s = sub.add_parser("script", help="print a Python script that rebuilds an object")
    s.add_argument("file")
    s.add_argument("--object")
    s.add_argument("--output", "-o")
    s.set_defaults(func=cmd_script)
    h = sub.add_parser("history", help="export an object's history graph")
    h.add_argument("file")
    h.add_argument("--object")
    h.add_argument("--format", choices=["dot", "graphml", "prov", "png", "svg"], default="dot")
    h.add_argument("--output", "-o")
    h.set_defaults(func=cmd_history)
    d = sub.add_parser("diff", help="why two results differ: compare their histories (exit 1 if they differ)")
    d.add_argument("a")
    d.add_argument("b")
    d.add_argument("--object", help="object to compare (in both files)")
    d.add_argument("--object-b", help="object in the second file, if it has another name")
    d.add_argument("--json", action="store_true", help="machine-readable output")
    d.set_defaults(func=cmd_diff)
    rp_ = sub.add_parser("repo", help="the object repository: submit, get, search, ls")
    rp_.add_argument("--repo", help="repository folder (default: $LTPDA_REPO)")
    rp_.add_argument("--db", help="database URL (default: SQLite in the folder; or $LTPDA_REPO_URL)")
    rsub = rp_.add_subparsers(dest="repo_command", required=True)
    rs = rsub.add_parser("submit", help="store the objects of one or more files with metadata")
    rs.add_argument("files", nargs="+")
    rs.add_argument("--experiment", default="")
    rs.add_argument("--keywords", default="", help="comma-separated")
    rs.add_argument("--author", default="")
    rs.add_argument("--description", default="")
    rs.add_argument("--json", action="store_true")
    rg = rsub.add_parser("get", help="retrieve an object (by id, hash, history id or name) into a file")
    rg.add_argument("key")
    rg.add_argument("--output", "-o")
    rq = rsub.add_parser("search", help="find objects by type, operation, parameter values, metadata")
    for opt in ("type", "name", "op", "experiment", "keyword", "author"):
        rq.add_argument(f"--{opt}")
    rq.add_argument("--param", action="append", metavar="KEY=VALUE",
                    help="parameter of a history node; VALUE is a Python literal (2, 0.5, True) or else text; "
                         "quote text that looks like a number: \"name='2024'\"")
    rq.add_argument("--derived-from", help="node id of an input: every result derived from it")
    rq.add_argument("--limit", type=int)
    rq.add_argument("--json", action="store_true")
    rl = rsub.add_parser("ls", help="list the newest entries")
    rl.add_argument("--limit", type=int)
    rl.add_argument("--json", action="store_true")
    rp_.set_defaults(func=cmd_repo)
    sw = sub.add_parser("sweep", help="run a pipeline over a grid or a Monte-Carlo sample of its settings")
    sw.add_argument("pipeline")
    sw.add_argument("--grid", action="append", metavar="KEY=V1,V2", help="grid values of a setting (repeatable)")
    sw.add_argument("--samples", type=int, help="number of Monte-Carlo members")
    sw.add_argument("--seed", type=int, help="seed of the Monte-Carlo draws")
    sw.add_argument("--vary", action="append", metavar="KEY=KIND:A:B",
                    help="distribution of a setting: normal:MEAN:SIGMA, uniform:LOW:HIGH, lognormal:MEDIAN:SIGMA_LN")
    sw.add_argument("--set", action="append", metavar="KEY=VALUE", help="setting shared by every member")
    sw.add_argument("--keys", help="comma-separated scalar results to tabulate (default: all scalar Constants)")
    sw.add_argument("--executor", choices=["serial", "dask"], default="serial")
    sw.add_argument("--scheduler", help="Dask scheduler address (tcp://host:8786); default a local cluster")
    sw.add_argument("--cache", metavar="DIR", help="result cache shared by the members")
    sw.add_argument("--repo", help="submit every member's results to this repository folder")
    sw.add_argument("--db", help="database URL of that repository (default: SQLite in the folder)")
    sw.add_argument("--out", default="sweep")
    sw.set_defaults(func=cmd_sweep)
    i = sub.add_parser("info", help="list the objects of a file")
    i.add_argument("file")
    i.set_defaults(func=cmd_info_any)
    cv = sub.add_parser("convert", help="convert an LTPDA MAT-file into a netCDF file with history")
    cv.add_argument("input")
    cv.add_argument("output")
    cv.add_argument("--symbolic", metavar="JSON",
                    help='expressions for symbolic ssm matrices, e.g. \'{"A": [["0", "1"], ["-K/M", "-DAMP/M"]]}\'')
    cv.set_defaults(func=cmd_convert)
    return p


def _configure_output(verbose: int, quiet: bool) -> None:
    """Logging level and progress bars from ``-v``/``-q`` (the library itself adds no handler)."""
    import logging

    from .core.progress import get_logger, set_progress

    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    logger = get_logger()
    if not any(getattr(h, "_ltpda_cli", False) for h in logger.handlers):
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
        handler._ltpda_cli = True  # type: ignore[attr-defined]
        logger.addHandler(handler)
    logger.setLevel(level)
    if quiet:
        set_progress(False)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``ltpda`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    args = build_parser().parse_args(argv)
    _configure_output(args.verbose, args.quiet)
    try:
        return int(args.func(args) or 0)
    except SystemExit:
        raise
    except CliError as exc:
        print(f"ltpda {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"ltpda {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if debug:
            import traceback

            traceback.print_exc()
        print(f"ltpda {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2


def _one_line(exc: BaseException) -> str:
    from .core.errors import LtpdaError

    text = " ".join(str(exc).split()) or "(no message)"
    if isinstance(exc, (LtpdaError, FileNotFoundError, FileExistsError)):
        return text
    return f"{type(exc).__name__}: {text}"


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
