"""Execution: executors (serial, Dask), the content-addressed result cache, replay through
them, and parameter sweeps of pipelines.
"""

from .cache import ResultCache, using_cache
from .executor import DaskExecutor, Executor, SerialExecutor, get_executor
from .replay import replay_with
from .sweep import Distribution, member_settings, sweep, sweep_table

__all__ = ["DaskExecutor", "Distribution", "Executor", "ResultCache", "SerialExecutor", "get_executor",
           "member_settings", "replay_with", "sweep", "sweep_table", "using_cache"]
