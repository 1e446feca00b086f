"""Errors that reach a user.

Every error usd-xform raises on purpose derives from :class:`UsdXformError`; its
``str()`` is one line that names what and where (a file, a prim, a target), fit to
print after ``usd-xform: `` or to return as an HTTP 4xx ``detail``.  The CLI maps
them to exit code 2 and the service to a 4xx status; anything else is a bug.
"""

from __future__ import annotations


class UsdXformError(Exception):
    """Base class of the errors usd-xform reports to a user."""

    #: HTTP status the service answers with for this error.
    http_status: int = 422


class InputError(UsdXformError):
    """An input file is missing, unreadable, not USD, or fails to compose."""

    http_status = 422


class UsageError(UsdXformError):
    """Options or a request that do not make sense together (bad flag values, ...)."""

    http_status = 400


class TargetError(UsdXformError):
    """A rewrite/mirror target that cannot be honoured (unknown prim, not Xformable,
    singular parent, ...).  The message names the target."""

    http_status = 422


class OutputError(UsdXformError):
    """An output cannot be written (directory missing, not writable, bad extension)."""

    http_status = 422


class ClusterError(UsdXformError):
    """A Dask cluster that cannot be used: ``distributed`` not installed, the scheduler
    unreachable or without workers, workers that cannot run usd-xform (another
    version, missing), or a connection lost mid-run."""

    http_status = 503
