"""One finding: :class:`Finding` (a problem at one prim, joint or instance, at one
time) and its :class:`Severity`, and :func:`make_finding`, the way the check makes them."""

from __future__ import annotations

from enum import Enum
from typing import Any

from pydantic import BaseModel, Field


class Severity(str, Enum):
    """How bad a finding is; ordered ``info < warning < error``."""

    INFO = "info"
    WARNING = "warning"
    ERROR = "error"

    @property
    def rank(self) -> int:
        """0 for info, 1 for warning, 2 for error (for ``--fail-on`` comparisons)."""
        return _RANK[self]


_RANK = {Severity.INFO: 0, Severity.WARNING: 1, Severity.ERROR: 2}


class Finding(BaseModel):
    """One problem at one prim (or joint), at one time.

    ``time`` is ``None`` for the default value.  ``data`` carries the measured
    values (shear angle in degrees, determinant, quaternion length, ...) and, for
    fixes, what they need.  ``attr`` names the offending attribute where one can
    be named, ``joint`` the UsdSkel joint path for skeleton findings, ``layer`` the
    identifier of the layer holding the strongest opinion for ``attr`` (the file
    to edit), filled in by the check engine.  ``instance`` is the index into a
    PointInstancer's arrays (``prim`` is the instancer, ``attr`` the array) for a
    finding on one instance.
    """

    file: str
    prim: str
    rule: str
    code: str
    severity: Severity
    time: float | None = None
    message: str
    data: dict[str, Any] = Field(default_factory=dict)
    joint: str | None = None
    attr: str | None = None
    layer: str | None = None
    instance: int | None = None


#: The customData key path of the suppressions in an asset (:mod:`usd_xform.check.suppressions`).
SUPPRESSION_KEY = "usdXform:ignore"
#: ``data`` keys of a suppressed finding: the prim holding the entry, the entry as written.
SUPPRESSED_BY, SUPPRESSION = "suppressed_by", "suppression"

#: The fields of a :class:`Finding`, in their (JSON) order.
FINDING_FIELDS = tuple(Finding.model_fields)


def make_finding(values: dict[str, Any]) -> Finding:
    """A :class:`Finding` of ``values`` (every field of :data:`FINDING_FIELDS`, in that
    order, already of its type), without pydantic's validation: what
    ``Finding.model_construct`` makes, at a tenth of its cost (a check may make one
    per prim of a large stage)."""
    finding = object.__new__(Finding)
    object.__setattr__(finding, "__dict__", values)
    object.__setattr__(finding, "__pydantic_fields_set__", set(FINDING_FIELDS))
    object.__setattr__(finding, "__pydantic_extra__", None)
    object.__setattr__(finding, "__pydantic_private__", None)
    return finding
