#!/usr/bin/env python3
"""docs/http-api.md against the OpenAPI document (server/http/openapi.json), both ways.

    check_docs.py [--doc docs/http-api.md] [--openapi server/http/openapi.json]

- the route table under "## Routes" (method, path) is the document's set of operations;
- the error table under "## Errors" (status, code) is the set of (status, code) pairs that the
  document's responses allow (its operations and its x-unrouted-responses), and its codes are
  the ErrorCode enum.
Standard library only; exit 1 with every difference listed.
"""

import argparse
import json
import os
import re
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
METHODS = ("get", "put", "post", "delete", "options", "head", "patch", "trace")


def section(text, heading):
    """The lines of the `## heading` section, up to the next `## `."""
    m = re.search(r"^## %s\n(.*?)(?=^## |\Z)" % re.escape(heading), text, re.M | re.S)
    if not m:
        raise SystemExit("check_docs: no section '## %s'" % heading)
    return m.group(1).splitlines()


def table_rows(lines, first_header):
    """The cells of the first Markdown table whose header starts with `first_header`."""
    rows, inside = [], False
    for line in lines:
        cells = [c.strip() for c in line.strip().strip("|").split("|")] if line.startswith("|") else None
        if cells is None:
            if inside:
                break
            continue
        if not inside:
            inside = cells[0] == first_header
            continue
        if set(cells[0]) <= set("-: "):
            continue
        rows.append(cells)
    return rows


def code_span(cell):
    m = re.search(r"`([^`]+)`", cell)
    return m.group(1) if m else None


def documented_routes(text):
    routes = set()
    for cells in table_rows(section(text, "Routes"), "method"):
        routes.add((code_span(cells[0]), code_span(cells[1])))
    return routes


def documented_errors(text):
    return {(int(cells[0]), code_span(cells[1]))
            for cells in table_rows(section(text, "Errors"), "status")}


def resolve(document, node):
    while isinstance(node, dict) and "$ref" in node:
        target = document
        for key in node["$ref"][2:].split("/"):
            target = target[key.replace("~1", "/").replace("~0", "~")]
        node = target
    return node


def error_codes(document, schema, depth=0):
    """The codes an error response's schema allows: the const or enum at error.code (a $ref
    there, to the whole ErrorCode enum, restricts nothing and is skipped)."""
    schema = resolve(document, schema)
    if depth > 20 or not isinstance(schema, dict):
        return set()
    codes = set()
    code = schema.get("properties", {}).get("error", {})
    code = resolve(document, code).get("properties", {}).get("code", {}) if isinstance(code, dict) else {}
    if "const" in code:
        codes.add(code["const"])
    codes.update(code.get("enum", []))
    for key in ("allOf", "anyOf", "oneOf"):
        for sub in schema.get(key, []):
            codes |= error_codes(document, sub, depth + 1)
    return codes


def api_errors(document):
    """(status, code) of every error the document's responses allow."""
    response_sets = [op["responses"] for item in document["paths"].values()
                     for method, op in item.items() if method in METHODS]
    unrouted = document.get("x-unrouted-responses", {})
    response_sets += [v for v in unrouted.values() if isinstance(v, dict)]
    pairs = set()
    for responses in response_sets:
        for status, response in responses.items():
            media = resolve(document, response).get("content", {}).get("application/json", {})
            for code in error_codes(document, media.get("schema", {})):
                pairs.add((int(status), code))
    return pairs


def api_routes(document):
    return {(method.upper(), path) for path, item in document["paths"].items()
            for method in item if method in METHODS}


def compare(label, in_doc, in_api):
    problems = []
    for item in sorted(in_doc - in_api, key=str):
        problems.append("%s in docs/http-api.md, not in the OpenAPI document: %s" % (label, item))
    for item in sorted(in_api - in_doc, key=str):
        problems.append("%s in the OpenAPI document, not in docs/http-api.md: %s" % (label, item))
    return problems


def main(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument("--doc", default=os.path.join(ROOT, "docs", "http-api.md"))
    parser.add_argument("--openapi", default=os.path.join(ROOT, "server", "http", "openapi.json"))
    args = parser.parse_args(argv)
    with open(args.doc, encoding="utf-8") as f:
        text = f.read()
    with open(args.openapi, encoding="utf-8") as f:
        document = json.load(f)
    routes, errors = documented_routes(text), documented_errors(text)
    enum = set(document["components"]["schemas"]["ErrorCode"]["enum"])
    problems = compare("route", routes, api_routes(document))
    problems += compare("error", errors, api_errors(document))
    problems += compare("error code", {c for _, c in errors}, enum)
    for p in problems:
        print(p)
    print("%d routes, %d error codes (%d status-code pairs) compared: %s"
          % (len(routes), len(enum), len(errors), "FAILED" if problems else "ok"))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
