"""load_targets (pydantic parses and validates the file in one pass): the same spec,
and the same messages, as the json module's document validated by parse_targets."""

from __future__ import annotations

import json

import pytest

from usd_xform.errors import UsageError
from usd_xform.rewrite.targets import load_targets, parse_targets

EYE = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


@pytest.mark.parametrize("raw", [
    json.dumps({"targets": [{"prim": "/A", "world": EYE}, {"prim": "/B", "match": "/A", "time": [1, 2.5]},
                            {"prim": "/C", "aim": {"at": [0, 1, 0], "up": {"mode": "vector", "vector": [0, 0, 1]}}}],
                "time": "all"}).encode(),
    b'{"targets": [{"prim": "/A", "match": "/B", "time": "5"}]}',  # a number in a string, as parse_targets takes it
])
def test_a_valid_file_gives_the_spec_of_its_document(tmp_path, raw):
    (tmp_path / "t.json").write_bytes(raw)
    spec = load_targets(tmp_path / "t.json")
    assert spec == parse_targets(json.loads(raw))
    assert [t.model_fields_set for t in spec.targets] == [t.model_fields_set for t in parse_targets(json.loads(raw)).targets]


@pytest.mark.parametrize("raw", [
    b'{"targets": [',  # not JSON
    b'\xef\xbb\xbf{"targets": []}',  # a byte order mark
    b'{"targets": [{"prim": "/\xe9"}]}',  # not UTF-8
    b"[1, 2]",  # not an object
    b'{"targets": []}',
    b'{"targets": [{"prim": "/A"}]}',
    b'{"targets": [{"prim": "/A", "world": [[NaN, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}]}',
    b'{"targets": [{"prim": 5, "match": "/B"}]}',
    b'{"targets": [{"prim": "/A", "match": "/B", "time": 1e400}]}',
])
def test_a_bad_file_is_refused_as_before(tmp_path, raw):
    path = tmp_path / "t.json"
    path.write_bytes(raw)
    with pytest.raises(UsageError) as caught:
        load_targets(path)
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except UnicodeDecodeError as exc:
        expected = f"{path}: cannot read the targets file ({exc})"
    except json.JSONDecodeError as exc:
        expected = f"{path}: not JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
    else:
        with pytest.raises(UsageError) as validated:
            parse_targets(data, str(path))
        expected = str(validated.value)
    assert str(caught.value) == expected
