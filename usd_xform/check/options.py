"""Options of a check run (the ``usd-xform check`` flags, the service's request)."""

from __future__ import annotations

from pydantic import BaseModel, Field

#: Default cap on the findings of one rule on one PointInstancer array.
MAX_INSTANCE_FINDINGS = 100

from usd_xform.conventions import QUATERNION_TOLERANCE, SHEAR_TOLERANCE_DEG, SINGULAR_TOLERANCE


class CheckOptions(BaseModel):
    """What to check and with which tolerances.

    ``select`` / ``extend_select`` / ``ignore`` hold rule slugs or codes, or ``ALL``
    (see :func:`usd_xform.check.select_rules`): ``None`` select is the default rule
    selection, ``extend_select`` adds rules to it, ``ignore`` removes them;
    ``time`` restricts the check to one time code instead of the default value plus
    every authored time sample.  ``max_instance_findings`` caps the findings of one
    rule on one PointInstancer array (``None``: no cap); what is left out is counted in
    one more finding of that rule (see :mod:`usd_xform.check.instances`).
    """

    select: list[str] | None = None
    extend_select: list[str] = Field(default_factory=list)
    ignore: list[str] = Field(default_factory=list)
    shear_tolerance: float = Field(default=SHEAR_TOLERANCE_DEG, ge=0, description="degrees")
    singular_tolerance: float = Field(default=SINGULAR_TOLERANCE, ge=0)
    quaternion_tolerance: float = Field(default=QUATERNION_TOLERANCE, ge=0)
    time: float | None = None
    max_instance_findings: int | None = Field(default=MAX_INSTANCE_FINDINGS, ge=0)


class FixOptions(BaseModel):
    """Where and how ``--fix`` writes: ``mode`` is an :class:`usd_xform.edits.EditMode`
    value (``output`` with ``output`` = OUT, ``overlay`` with OUT, or ``in_place``);
    ``unsafe`` also applies the fixes that change the look."""

    mode: str
    output: str | None = None
    unsafe: bool = False
