"""A UsdValidation client that knows nothing of usd-xform (run as a subprocess, with the
plugin on PXR_PLUGINPATH_NAME or not).

    python usdvalidation_client.py FILE...            # ValidationContext(keywords=["usdXform"])
    python usdvalidation_client.py --time 2 FILE...   # ... .Validate(stage, ValidationTimeRange(2))
    python usdvalidation_client.py --keyword XF006 FILE...  # ValidationContext(keywords=["XF006"])

Prints one JSON object: ``imported_before`` (whether usd_xform was imported before the
context was built), ``validators`` (name -> doc, keywords, schema types, plugin) and
``errors`` (one per ValidationError: file, validator, name, type, prim, layer, message).
"""

from __future__ import annotations

import argparse
import json
import sys

from pxr import Usd, UsdValidation


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--time", type=float)
    parser.add_argument("--keyword", default="usdXform")
    parser.add_argument("files", nargs="*")
    args = parser.parse_args()
    imported_before = "usd_xform" in sys.modules
    context = UsdValidation.ValidationContext(keywords=[args.keyword])
    registry = UsdValidation.ValidationRegistry()
    validators = {m.name: {"doc": m.doc, "keywords": list(m.GetKeywords()), "schema_types": list(m.GetSchemaTypes()),
                           "plugin": m.plugin.name if m.plugin else None}
                  for m in registry.GetValidatorMetadataForKeyword("usdXform")}
    errors = []
    for file in args.files:
        stage = Usd.Stage.Open(file)
        found = context.Validate(stage) if args.time is None else \
            context.Validate(stage, UsdValidation.ValidationTimeRange(Usd.TimeCode(args.time)))
        for error in found:
            (site,) = error.GetSites()
            layer = site.GetLayer()
            errors.append({"file": file, "validator": error.GetValidator().GetMetadata().name, "name": error.GetName(),
                           "type": error.GetType().displayName, "prim": str(site.GetPrim().GetPath()),
                           "layer": layer.identifier if layer else None, "message": error.GetMessage()})
    json.dump({"imported_before": imported_before, "validators": validators, "errors": errors}, sys.stdout)


if __name__ == "__main__":
    main()
