"""openapi.yaml is what the app generates; every operation documents both bodies and examples."""

from __future__ import annotations

from pathlib import Path

import yaml

from service.main import create_app
from usd_xform.cli import main

REPO = Path(__file__).resolve().parents[2]
OPENAPI = REPO / "openapi.yaml"
REGENERATE = "usd-xform serve --print-openapi > openapi.yaml"


def test_openapi_yaml_is_in_sync_with_the_app():
    assert OPENAPI.is_file(), f"openapi.yaml is missing; run: {REGENERATE}"
    assert yaml.safe_load(OPENAPI.read_text()) == create_app().openapi(), f"openapi.yaml drifted; run: {REGENERATE}"


def test_print_openapi_writes_the_file_content(capsys):
    assert main(["serve", "--print-openapi"]) == 0
    assert capsys.readouterr().out == OPENAPI.read_text()


def test_operations_document_both_bodies_examples_and_errors():
    schema = create_app().openapi()
    components = schema["components"]["schemas"]
    for path in ("/v1/check", "/v1/decompose", "/v1/mirror", "/v1/rewrite"):
        operation = schema["paths"][path]["post"]
        content = operation["requestBody"]["content"]
        json_model = content["application/json"]["schema"]["$ref"].rsplit("/", 1)[1]
        assert json_model in components and components[json_model].get("examples"), json_model
        assert "path" in components[json_model]["required"]
        assert content["multipart/form-data"]["schema"]["required"] == ["file"]
        assert {"401", "403", "413", "415", "422", "504"} <= set(operation["responses"])
        assert operation["security"] == [{"bearer": []}, {}]
    ids = [op["operationId"] for item in schema["paths"].values() for op in item.values()]
    assert len(ids) == len(set(ids)) and "check-check" in ids


def test_the_jobs_endpoints_document_both_bodies_and_their_answers():
    paths = create_app().openapi()["paths"]
    submit = paths["/v1/jobs"]["post"]
    content = submit["requestBody"]["content"]
    assert content["application/json"]["schema"]["$ref"].endswith("/JobRequest")
    assert content["multipart/form-data"]["schema"]["required"] == ["operation", "file"]
    assert {"202", "401", "403", "404", "413", "415", "422", "429"} <= set(submit["responses"])
    assert {"200", "404", "409", "413"} <= set(paths["/v1/jobs/{job_id}/result"]["get"]["responses"])
    assert set(paths["/v1/jobs/{job_id}"]) == {"get", "delete"} and "get" in paths["/v1/jobs"]
