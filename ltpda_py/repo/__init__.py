"""The object repository: submit, retrieve and search analysis objects (SQLite or PostgreSQL).

See :class:`Repository`; the command line is ``ltpda repo submit | get | search | ls``.
"""

from .repository import Entry, Repository, RepositoryError, content_hash

__all__ = ["Entry", "Repository", "RepositoryError", "content_hash"]
