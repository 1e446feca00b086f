"""The matrix a matrix finding is about, read back from its stage by usd-core.

Findings carry the measured values, not the matrix; the HTML report draws a few of them
(:func:`usd_xform.report.html.render_html` asks for the ones it draws), so they are read
here, one usd-core call per finding:

* a prim's local matrix (``sheared-local``, ``negative-determinant``, ``singular``,
  ``non-finite``, ``projective-matrix`` on a prim): ``UsdGeom.Xformable.GetLocalTransformation``
  at the finding's time;
* a prim's world matrix (``sheared-world``): ``UsdGeom.XformCache.GetLocalToWorldTransform``;
* a joint's ``bindTransforms`` / ``restTransforms`` entry (``attr`` names which);
* an animated joint (the finding's prim is the SkelAnimation):
  ``UsdSkel.MakeTransform`` of its translation, rotation and scale at the time.

Anything else (another rule, a prim or joint that is gone, a file that no longer opens)
gives None.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence

import numpy as np
from pxr import Usd, UsdGeom, UsdSkel

from usd_xform.errors import UsdXformError
from usd_xform.read import open_stage
from usd_xform.report.html import MATRIX_RULES
from usd_xform.report.models import Finding

_SKELETON_ATTRS = {"bindTransforms": "GetBindTransformsAttr", "restTransforms": "GetRestTransformsAttr"}


def _code(time: float | None) -> Usd.TimeCode:
    return Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)


def _joint_index(joints, joint: str) -> int | None:
    names = [str(j) for j in joints or ()]
    return names.index(joint) if joint in names else None


def _skeleton_matrix(prim: Usd.Prim, finding: Finding):
    getter = _SKELETON_ATTRS.get(finding.attr or "")
    if getter is not None:
        skel = UsdSkel.Skeleton(prim)
        k = _joint_index(skel.GetJointsAttr().Get(), finding.joint)
        values = getattr(skel, getter)().Get()
        return None if k is None or values is None or k >= len(values) else values[k]
    anim = UsdSkel.Animation(prim)
    if not anim:
        return None
    k = _joint_index(anim.GetJointsAttr().Get(), finding.joint)
    code = _code(finding.time)
    channels = [a.Get(code) for a in (anim.GetTranslationsAttr(), anim.GetRotationsAttr(), anim.GetScalesAttr())]
    if k is None or any(c is None or k >= len(c) for c in channels):
        return None
    return UsdSkel.MakeTransform(channels[0][k], channels[1][k], channels[2][k])


def _matrix(stage: Usd.Stage, finding: Finding, caches: dict) -> np.ndarray | None:
    if finding.rule not in MATRIX_RULES:
        return None
    prim = stage.GetPrimAtPath(finding.prim)
    if not prim:
        return None
    if finding.joint is not None:
        value = _skeleton_matrix(prim, finding)
    elif finding.rule == "sheared-world":
        cache = caches.get(finding.time)
        if cache is None:
            cache = caches[finding.time] = UsdGeom.XformCache(_code(finding.time))
        value = cache.GetLocalToWorldTransform(prim)
    else:
        xformable = UsdGeom.Xformable(prim)
        value = xformable.GetLocalTransformation(_code(finding.time)) if xformable else None
    return None if value is None else np.array(value, dtype=np.float64).reshape(4, 4)


def finding_matrices(findings: Sequence[Finding], files: Mapping[str, str] | None = None) -> list[np.ndarray | None]:
    """The (4, 4) matrix of each finding (None where there is none), read from its file.

    Parameters
    ----------
    findings : sequence of Finding
    files : mapping, optional
        The path to open for a finding's ``file`` where it is not the path itself (the
        service names its inputs by label).
    """
    out: list[np.ndarray | None] = [None] * len(findings)
    by_file: dict[str, list[int]] = defaultdict(list)
    for i, f in enumerate(findings):
        by_file[f.file].append(i)
    for file, rows in by_file.items():
        mask = Usd.StagePopulationMask([findings[i].prim for i in rows])
        try:  # only these prims (and their ancestors) are composed; warnings were the check's to show
            stage = open_stage((files or {}).get(file, file), diagnostics=[], mask=mask)
        except UsdXformError:
            continue
        caches: dict = {}
        for i in rows:
            out[i] = _matrix(stage, findings[i], caches)
    return out
