"""GET /v1/rules: the registry, as ``usd-xform rules --format json`` gives it."""

from __future__ import annotations

from usd_xform.check.rules import all_rules


def test_rules_are_the_registry(client):
    response = client.get("/v1/rules")
    assert response.status_code == 200
    assert response.json() == [rule.metadata() for rule in all_rules()]
    assert {"sheared-local", "sheared-world", "non-unit-quaternion"} <= {r["slug"] for r in response.json()}
