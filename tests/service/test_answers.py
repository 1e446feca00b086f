"""service.answers: relabelling rendered JSON as text, and answers spliced around it."""

from __future__ import annotations

import json
from typing import Any

import pytest
from pydantic_core import to_json

from service.answers import JSONFile, RawJSON, Relabel, answer_json, server_timing
from service.models import CheckResponse, OperationResponse

ROOT = '/srv/assets "x" \\ ü'
INPUT = f"{ROOT}/shots/in.usda"


def _walk(value: Any, pairs: list[tuple[str, str]]) -> Any:
    if isinstance(value, str):
        for old, new in pairs:
            value = value.replace(old, new)
        return value
    if isinstance(value, dict):
        return {_walk(k, pairs): _walk(v, pairs) for k, v in value.items()}
    if isinstance(value, list):
        return [_walk(v, pairs) for v in value]
    return value


DOCUMENT = {
    "findings": [
        {"file": INPUT, "layer": f"{ROOT}/shots/sub.usda", "message": f"at {INPUT}: \n\t\x01 \"quoted\" \\ back",
         "data": {"ratio": 1e-05, "big": 1e16, "n": 3, INPUT: [f"{ROOT}/a", "/srv/other/b"]}},
        {"file": "shots/in.usda", "message": "/not a root/", "data": {}},
    ],
    "summary": {"files": 1},
}


@pytest.mark.parametrize("label", ["in.usda", 'My "rig" \\ ü.usda', "", "/srv/assets \"x\" \\ ü/shots/in.usda"])
def test_relabelled_json_text_is_the_relabelled_document(label):
    relabel = Relabel(INPUT, label, [ROOT, "/srv/other"])
    text = to_json(DOCUMENT).decode()
    pairs = [(INPUT, label), (ROOT + "/", ""), ("/srv/other/", "")]
    assert relabel.json(text) == to_json(_walk(DOCUMENT, pairs)).decode()
    assert relabel.value(DOCUMENT) == _walk(DOCUMENT, pairs)
    assert relabel.text(f"{INPUT} and {ROOT}/a") == _walk(f"{INPUT} and {ROOT}/a", pairs)


def test_nothing_relabelled():
    assert not Relabel(None) and Relabel(INPUT, "x")
    assert Relabel(None).json(to_json(DOCUMENT).decode()) == to_json(DOCUMENT).decode()


RESULTS = [
    {"file": "rig.usda", "report": DOCUMENT, "output": None, "failed": True},
    {"file": "ü.usda", "report": [1.5, None], "failed": False,
     "output": {"filename": "rig.fixed.usda", "format": "usda", "mode": "output", "size": 12, "sha256": "ab" * 32,
                "content_base64": "eA=="}},
]


@pytest.mark.parametrize("result", RESULTS)
def test_an_answer_is_the_models_dump(result, tmp_path):
    expected = CheckResponse.model_validate(result).model_dump_json().encode()
    assert answer_json(CheckResponse, result).read() == expected
    rendered = to_json(result["report"])
    assert answer_json(CheckResponse, {**result, "report": RawJSON(rendered)}).read() == expected
    kept = tmp_path / "report.json"
    kept.write_bytes(rendered)
    answer = answer_json(CheckResponse, {**result, "report": JSONFile(str(kept))})
    kept.unlink()  # opened already: sent after the request's directory is gone
    assert answer.size == len(expected) and answer.read() == expected


def test_a_large_file_is_sent_in_blocks(tmp_path):
    kept = tmp_path / "report.json"
    kept.write_text(json.dumps(list(range(400_000))))
    blocks = list(answer_json(OperationResponse, {"file": "x", "report": JSONFile(str(kept))}))
    assert len(blocks) > 2 and max(map(len, blocks)) <= 1 << 20
    assert json.loads(b"".join(blocks))["report"] == list(range(400_000))


def test_a_missing_required_field_is_refused():
    with pytest.raises(ValueError):
        answer_json(CheckResponse, {"file": "x", "report": RawJSON(b"{}")})


def test_server_timing():
    assert server_timing({"upload": 0.0125, "check": 2.0}) == "upload;dur=12.5, check;dur=2000.0"
