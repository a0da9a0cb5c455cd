"""Execution: executors (serial, Dask), the content-addressed result cache, replay through
them, and parameter sweeps of pipelines.
"""

from .cache import ResultCache
from .executor import DaskExecutor, Executor, SerialExecutor, get_executor
from .replay import replay_with

__all__ = ["DaskExecutor", "Executor", "ResultCache", "SerialExecutor", "get_executor", "replay_with"]
