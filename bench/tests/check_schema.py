#!/usr/bin/env python3
"""Validate scenario suites against docs/scenario-schema.json (JSON Schema draft 2020-12).

usage: check_schema.py SCHEMA SUITE... [--bad-dir DIR]
Every SUITE must validate; every *.yaml in DIR must NOT validate. Exit 0 ok, 1 mismatch, 77 skip
(python3-jsonschema or python3-yaml missing)."""
import json
import pathlib
import sys

try:
    import jsonschema
    import yaml
except ImportError as e:  # pragma: no cover
    print(f"SKIP: {e} (install python3-jsonschema python3-yaml)")
    sys.exit(77)


def main(argv):
    bad_dir = None
    if "--bad-dir" in argv:
        i = argv.index("--bad-dir")
        bad_dir = pathlib.Path(argv[i + 1])
        argv = argv[:i] + argv[i + 2:]
    schema = json.loads(pathlib.Path(argv[0]).read_text())
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    v = cls(schema)
    rc = 0
    for suite in argv[1:]:
        doc = yaml.safe_load(pathlib.Path(suite).read_text())
        errs = sorted(v.iter_errors(doc), key=lambda e: list(e.path))
        if errs:
            rc = 1
            for e in errs:
                print(f"FAIL {suite}: {'/'.join(map(str, e.path))}: {e.message[:200]}")
        else:
            print(f"ok   {suite}")
    if bad_dir:
        files = sorted(bad_dir.glob("*.yaml"))
        if not files:
            print(f"FAIL no bad suites in {bad_dir}")
            rc = 1
        for f in files:
            doc = yaml.safe_load(f.read_text())
            if v.is_valid(doc):
                rc = 1
                print(f"FAIL {f}: accepted by the schema but must be rejected")
            else:
                print(f"ok   {f} rejected")
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
