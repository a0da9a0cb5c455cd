"""The ``ltpda`` command: run, replay, script, history, info.

Examples
--------
::

    ltpda run pipelines/eh1_heater_experiment.py --set amplitude=0.02 --out out/
    ltpda replay out/results.nc            # exit 0 only if every object replays
    ltpda script out/results.nc --object F_x > rebuild_F_x.py
    ltpda history out/results.nc --object F_x --format dot > F_x.dot
    ltpda info out/results.nc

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
    from .core.collection import Collection

    if name is None:
        return obj
    items = dict(_objects(obj))
    if name in items:
        return items[name]
    if isinstance(obj, Collection) and name in obj:
        return obj[name]
    raise SystemExit(f"ltpda: no object {name!r} in the file; objects: {', '.join(items)}")


def cmd_run(args: argparse.Namespace) -> int:
    from .pipeline import parse_settings, run_pipeline

    settings = parse_settings(args.set or [])
    out = run_pipeline(args.pipeline, settings, args.out)
    print(f"saved {len(out['results'])} objects with history to {out['file']}")
    for fig in out["figures"]:
        print(f"figure: {fig}")
    if out["summary"]:
        print(json.dumps(out["summary"], indent=2, default=float))
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from .core.errors import LtpdaError
    from .core.replay import replay_many
    from .io.netcdf import load

    obj = load(args.file)
    pairs = _objects(obj)
    width = max([len(p) for p, _ in pairs] + [6])
    failures = 0
    print(f"{'object':<{width}}  {'node':<12}  result")
    try:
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
    if args.format == "png" and not args.output:
        raise SystemExit("ltpda history: --format png needs --output FILE.png")
    if args.output:
        write_graph(obj if args.format == "prov" else obj.history, args.output, args.format)
        print(f"wrote {args.output}")
    elif args.format == "dot":
        sys.stdout.write(to_dot(obj.history))
    elif args.format == "prov":
        print(json.dumps(to_prov(obj), indent=1))
    else:
        nx.write_graphml(obj.history.graph(), sys.stdout.buffer)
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


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``ltpda`` command."""
    p = argparse.ArgumentParser(prog="ltpda", description="Traceable LTPDA-style analysis: run, replay, inspect.")
    p.add_argument("--debug", action="store_true", help="show the full traceback of an error (any position)")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a pipeline and save its results with history")
    r.add_argument("pipeline")
    r.add_argument("--set", action="append", metavar="KEY=VALUE", help="pipeline parameter (repeatable)")
    r.add_argument("--out", default="out", help="output folder (default: out)")
    r.set_defaults(func=cmd_run)
    rp = sub.add_parser("replay", help="re-create every object of a file from its history and compare")
    rp.add_argument("file")
    rp.add_argument("--rtol", type=float, default=0.0)
    rp.add_argument("--atol", type=float, default=0.0)
    rp.add_argument("--rerecord", action="store_true",
                    help="re-run every node through the recording wrapper and require identical node ids")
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
    h.add_argument("--format", choices=["dot", "graphml", "prov", "png"], default="dot")
    h.add_argument("--output", "-o")
    h.set_defaults(func=cmd_history)
    i = sub.add_parser("info", help="list the objects of a file")
    i.add_argument("file")
    i.set_defaults(func=cmd_info)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``ltpda`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SystemExit:
        raise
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
