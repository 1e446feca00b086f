"""The UsdValidation plugin's ``plugInfo.json``, generated from the rule registry.

Run ``python -m usd_xform.usdvalidation.pluginfo`` after adding or changing a rule (a test
checks the shipped file is in sync): usd-core reads each validator's doc and keywords
from this file before it imports the plugin, so a rule missing here is not found by a
client's ``ValidationContext(keywords=["usdXform"])``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from usd_xform.check.rules import Rule, all_rules
from usd_xform.check.hosted import host_name
from usd_xform.usdvalidation import PLUGIN_NAME, plugin_path, validator_metadata

HEADER = "# Generated from the rule registry by `python -m usd_xform.usdvalidation.pluginfo`; do not edit.\n"
PATH = Path(plugin_path()) / "plugInfo.json"


def plug_info(rules: list[Rule] | None = None) -> str:
    """The text of ``plugInfo.json``: one python plugin, one stage validator per rule."""
    rules = all_rules() if rules is None else rules
    validators = {host_name(rule): validator_metadata(rule) for rule in rules}
    plugin = {"Type": "python", "Name": PLUGIN_NAME, "Info": {"Validators": validators}}
    return HEADER + json.dumps({"Plugins": [plugin]}, indent=4) + "\n"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    path = Path(argv[0]) if argv else PATH
    path.write_text(plug_info(), encoding="utf-8")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
