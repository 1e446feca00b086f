"""The check on the real files of ../shared/corpus (MANIFEST.md names their features)."""

from __future__ import annotations

import re
from collections import Counter

import pytest

from tests.conftest import corpus_params
from usd_xform.check import CheckOptions, check_file

pytestmark = pytest.mark.corpus

#: Files with known errors (by path relative to the corpus): the error rules expected.
KNOWN_ERRORS = {
    "usdwg/test_assets/schemaTests/usdGeom/transforms/complex_transform.usda": {"sheared-local"},
    "openusd/pxr/usd/usdGeom/testenv/testUsdGeomExtentTransform/testPointBased.usda": {"sheared-local"},
    # ((1,2,3,4),(5,6,7,8),(9,10,11,12),(13,14,15,1)): projective, and its 3x3 has det 0
    "usdwg/test_assets/schemaTests/usdGeom/transforms/weird_matrix_transform.usda": {"projective-matrix", "singular"},
    "tinyusdz/tests/usda/fail-case/resetxformstack-invalid-order.usda": {"misplaced-reset-xform-stack"},
    "tinyusdz/tests/usda/need-investigation/xform-resetxformstack-000.usda": {"unknown-op-token"},
}

OPTIONS = CheckOptions(ignore=["asymmetric-pair"])


@pytest.mark.parametrize("path", corpus_params())
def test_errors_only_where_the_manifest_has_them(path, corpus):
    report = check_file(path, OPTIONS)
    assert report.error is None
    errors = {f.rule for f in report.findings if f.severity == "error"}
    assert errors == KNOWN_ERRORS.get(str(path.relative_to(corpus)), set())
    assert all(f.layer for f in report.findings if f.attr)


def _findings(corpus, rel, rule):
    report = check_file(corpus / rel, CheckOptions(select=[rule]))
    assert report.error is None
    return report.findings


def test_complex_transform_shear_op(corpus):
    (f,) = _findings(corpus, "usdwg/test_assets/schemaTests/usdGeom/transforms/complex_transform.usda", "sheared-local")
    assert (f.prim, f.attr, f.time) == ("/World/mesh", "xformOp:transform:shear", None)
    assert f.data["shear_angle"] == pytest.approx(26.565051177, abs=1e-6)  # asin(0.4472)


def test_weird_matrix_is_projective(corpus):
    (f,) = _findings(corpus, "usdwg/test_assets/schemaTests/usdGeom/transforms/weird_matrix_transform.usda",
                     "projective-matrix")
    assert (f.prim, f.attr, f.data["last_column"]) == ("/World/mesh", "xformOp:transform", [4.0, 8.0, 12.0, 1.0])


def test_shot_has_five_negative_determinants(corpus):
    found = _findings(corpus, "openusd/pxr/usd/plugin/usdAbc/testenv/testUsdAbcCamera/testShotFlattened.usd",
                      "negative-determinant")
    assert len(found) == 5
    assert {f.attr for f in found} == {"xformOp:transform"}


def test_skeleton_right_side_bind_transforms_are_reflected(corpus):
    found = _findings(corpus, "openusd/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLSkeleton/skeleton.usda",
                      "negative-determinant")
    bind = [f for f in found if f.attr == "bindTransforms"]
    assert len(bind) == 30
    assert all(f.prim == "/SkelChar/Skeleton" and f.time is None for f in bind)
    right = re.compile(r"(^|/)R[A-Z]")  # RShldr, RLeg, REye, ... and the joints under them
    assert all(right.search(f.joint) for f in bind), [f.joint for f in bind if not right.search(f.joint)]
    # the SkelAnimation's negative REye scale, at every sample
    anim = Counter(f.joint.rsplit("/", 1)[-1] for f in found if f.attr == "scales")
    assert anim["REye"] == 3
