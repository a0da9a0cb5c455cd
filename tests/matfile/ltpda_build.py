"""Hand-built LTPDA objects (MCOS) written with mat-io, for classes no real file is at hand for.

The property layout follows LTPDA 2.5.6 as seen in the real files of tests/data/ltpda
(``ao``, ``tsdata``, ``unit``, ``time``, ``plist``/``param``, ``history``/``minfo``/``provenance``)
and LTPDA's class definitions for ``pest``, ``collection``, ``fsdata``, ``xydata``, ``cdata``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

matio = __import__("pytest").importorskip("matio")
from matio.utils import MatlabOpaque  # noqa: E402

EMPTY = np.zeros((0, 0))


def s(text: str) -> np.ndarray:
    return np.array([text])


def cell(items: list[Any]) -> np.ndarray:
    out = np.empty((1, len(items)), dtype=object)
    for i, it in enumerate(items):
        out[0, i] = it
    return out


def unit(names: list[str], exps: list[float], vals: list[float] | None = None) -> MatlabOpaque:
    return MatlabOpaque({"strs": cell([s(n) for n in names]) if names else np.empty((0, 0), dtype=object),
                         "exps": np.array([exps], dtype=float) if names else EMPTY,
                         "vals": np.array([vals or [1.0] * len(names)], dtype=float) if names else EMPTY}, "unit")


def time(ms: float) -> MatlabOpaque:
    return MatlabOpaque({"utc_epoch_milli": np.array([[ms]])}, "time")


def plist(params: dict[str, Any]) -> MatlabOpaque:
    ps = [MatlabOpaque({"key": s(k), "val": v, "desc": s(""), "readonly": np.array([[False]])}, "param")
          for k, v in params.items()]
    arr = ps[0] if len(ps) == 1 else (np.array(ps, dtype=object).reshape(1, -1) if ps else EMPTY)
    return MatlabOpaque({"params": arr, "readonly": np.array([[False]]), "name": s(""), "description": s(""),
                         "mdlfile": s(""), "UUID": s("")}, "plist")


def history(method: str, cls: str, uuid: str, pl: dict[str, Any], inputs: list[Any] = (), invars=()) -> MatlabOpaque:
    minfo = MatlabOpaque({"mname": s(method), "mclass": s(cls), "mpackage": s("ltpda"), "mcategory": s("Helper"),
                          "mversion": s("v1hash"), "description": s(""), "children": EMPTY}, "minfo")
    creator = MatlabOpaque({"creator": s("tester"), "hostname": s("host"), "matlab_version": s("7.14 (R2012a)"),
                            "ltpda_version": s("2.5.6")}, "provenance")
    inh = inputs[0] if len(inputs) == 1 else (np.array(list(inputs), dtype=object).reshape(1, -1) if inputs else EMPTY)
    return MatlabOpaque({"methodInfo": minfo, "plistUsed": plist(pl), "methodInvars": cell([s(v) for v in invars]),
                         "inhists": inh, "proctime": np.array([[1.3e12]]), "UUID": s(uuid), "objectClass": s(cls),
                         "creator": creator}, "history")


def ao(data: MatlabOpaque, name: str, uuid: str = "u-ao", hist: Any = None) -> MatlabOpaque:
    return MatlabOpaque({"data": data, "hist": hist if hist is not None else history("ao", "ao", uuid + "-h", {}),
                         "procinfo": EMPTY, "plotinfo": EMPTY, "name": s(name), "description": s("built by hand"),
                         "mdlfile": s(""), "UUID": s(uuid)}, "ao")


def tsdata(y: np.ndarray, fs: float, t0_ms: float = 0.0, toffset_ms: float = 0.0, x: np.ndarray = EMPTY,
           yunits: MatlabOpaque | None = None, dy: np.ndarray = EMPTY) -> MatlabOpaque:
    return MatlabOpaque({"t0": time(t0_ms), "toffset": np.array([[toffset_ms]]), "fs": np.array([[fs]]),
                         "nsecs": np.array([[len(y) / fs]]), "xunits": unit(["s"], [1.0]), "x": x, "dx": EMPTY,
                         "yunits": yunits or unit([], []), "y": np.asarray(y).reshape(-1, 1), "dy": dy}, "tsdata")


def fsdata(f: np.ndarray, y: np.ndarray, yunits: MatlabOpaque, enbw: float = np.nan, navs: float = np.nan,
           fs: float = np.nan) -> MatlabOpaque:
    return MatlabOpaque({"t0": time(0.0), "navs": np.array([[navs]]), "fs": np.array([[fs]]),
                         "enbw": np.array([[enbw]]), "xunits": unit(["Hz"], [1.0]), "x": f.reshape(-1, 1),
                         "dx": EMPTY, "yunits": yunits, "y": y.reshape(-1, 1), "dy": EMPTY}, "fsdata")


def xydata(x: np.ndarray, y: np.ndarray, xunits: MatlabOpaque, yunits: MatlabOpaque, dx: np.ndarray = EMPTY
           ) -> MatlabOpaque:
    return MatlabOpaque({"xunits": xunits, "x": x.reshape(-1, 1), "dx": dx, "yunits": yunits,
                         "y": y.reshape(-1, 1), "dy": EMPTY}, "xydata")


def cdata(y: np.ndarray, yunits: MatlabOpaque, dy: np.ndarray = EMPTY) -> MatlabOpaque:
    return MatlabOpaque({"yunits": yunits, "y": np.atleast_2d(y), "dy": dy}, "cdata")


def pest(values: list[float], names: list[str], units: list[MatlabOpaque], cov: np.ndarray, dy: np.ndarray,
         chi2: float, dof: float, name: str = "fit") -> MatlabOpaque:
    uarr = np.array(units, dtype=object).reshape(1, -1)
    return MatlabOpaque({"dy": dy.reshape(1, -1), "y": np.array([values]), "names": cell([s(n) for n in names]),
                         "yunits": uarr, "pdf": EMPTY, "cov": cov, "corr": EMPTY, "chi2": np.array([[chi2]]),
                         "dof": np.array([[dof]]), "chain": EMPTY, "models": EMPTY,
                         "hist": history("xfit", "ao", "u-pest-h", {"FUNCTION": s("P(1)*x")}), "procinfo": EMPTY,
                         "plotinfo": EMPTY, "name": s(name), "description": s(""), "mdlfile": s(""),
                         "UUID": s("u-pest")}, "pest")


def collection(objs: list[Any], names: list[str]) -> MatlabOpaque:
    return MatlabOpaque({"objs": cell(objs), "names": cell([s(n) for n in names]),
                         "hist": history("collection", "collection", "u-coll-h", {}), "procinfo": EMPTY,
                         "plotinfo": EMPTY, "name": s("coll"), "description": s(""), "mdlfile": s(""),
                         "UUID": s("u-coll")}, "collection")


def save(path: Any, **variables: Any) -> str:
    matio.save_to_mat(str(path), variables, version="v7")
    return str(path)
