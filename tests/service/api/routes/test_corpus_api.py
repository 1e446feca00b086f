"""Real public files through the service: the same findings as the library, or a 403 that
names the dependencies outside the upload (as the library's own vetting finds them)."""

from __future__ import annotations

import pytest
from pxr import UsdUtils
from usd_assets import upload

from service.layer_deps import find_outside_dependencies
from usd_xform.check import check_file

FILES = [
    "usdwg/test_assets/schemaTests/usdGeom/transforms/complex_transform.usda",
    "usdwg/test_assets/schemaTests/usdGeom/transforms/weird_matrix_transform.usda",
    "usdwg/test_assets/USDZ/RiggedFigure/RiggedFigure.usdz",
    "openusd/pxr/usd/plugin/usdAbc/testenv/testUsdAbcCamera/testShotFlattened.usd",
    "openusd/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLSkeleton/skeleton.usda",
    "tinyusdz/tests/usdc/xform-resetxformstack-001.usdc",
]


def _key(finding) -> tuple:
    get = finding.get if isinstance(finding, dict) else lambda k: getattr(finding, k)
    return (get("prim"), get("code"), get("time"), get("joint"))


@pytest.mark.corpus
@pytest.mark.parametrize("relative", FILES)
def test_corpus_file_over_http_matches_the_library(corpus, client, tmp_path, relative):
    path = corpus / relative
    if not path.is_file():
        pytest.skip(f"{relative} not in this corpus")
    response = client.post("/v1/check", files=upload(path))
    refused, _ = find_outside_dependencies(str(path), [str(path.parent)])
    if refused:
        assert response.status_code == 403, response.text
        assert len(response.json()["not_opened"]) == len(refused)
        package = tmp_path / f"{path.stem}.usdz"  # the remedy: send the asset with its dependencies
        assert UsdUtils.CreateNewUsdzPackage(str(path), str(package))
        response = client.post("/v1/check", files=upload(package))
    assert response.status_code == 200, response.text
    served = sorted(map(_key, response.json()["report"]["findings"]), key=repr)
    assert served == sorted(map(_key, check_file(path).findings), key=repr)
