"""Checks shared by the operations that combine several series sample by sample."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..core.epoch import same_epoch
from ..core.errors import ShapeError

__all__ = ["check_epochs"]


def check_epochs(series: Sequence[Any], op: str) -> None:
    """ShapeError if two of ``series`` have absolute epochs that differ (a series without an
    epoch is on a relative axis and takes its partner's), as arithmetic refuses them: the
    samples are not simultaneous, so they are not combined sample by sample."""
    first = None
    for s in series:
        epoch = getattr(s, "epoch", None)
        if epoch is None:
            continue
        if first is None:
            first = s
        elif not same_epoch(first.epoch, epoch):
            raise ShapeError(f"{op}: epochs differ: {first.name!r} is on {first.epoch}, {s.name!r} on {epoch}; "
                             "the samples are not simultaneous (shift one with timeshift/align them first)")
