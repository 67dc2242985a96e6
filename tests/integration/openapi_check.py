"""Checks HTTP responses against granulard's OpenAPI document (server/http/openapi.json).

`check_response(method, target, status, headers, body)` finds the operation of the request (the
path template that matches, as the router matches it), the documented response of its status
and the media type of its Content-Type, and validates a JSON body against the response's schema
(JSON Schema 2020-12, `$ref`s resolved inside the document). It returns a list of problems,
empty when the response is one the document describes. A path no route has, or a method a path
does not take, is checked against the document's `x-unrouted-responses`.

Needs python3-jsonschema (Debian; deploy/install-deps.sh installs it).
"""

import json
import os
import re

try:
    import jsonschema
except ImportError as e:  # a clear message instead of a bare traceback in every test
    raise ImportError("the OpenAPI checks need python3-jsonschema "
                      "(apt-get install python3-jsonschema; deploy/install-deps.sh)") from e

DOCUMENT_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "server",
                             "http", "openapi.json")
METHODS = ("get", "put", "post", "delete", "options", "head", "patch", "trace")


def load_document(path=DOCUMENT_PATH):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def pointer(*parts):
    """A JSON pointer fragment ('#/a/b~1c') of the given keys."""
    return "#/" + "/".join(str(p).replace("~", "~0").replace("/", "~1") for p in parts)


def segments(path):
    """The non-empty segments of a path, as the router splits it."""
    return [s for s in path.split("/") if s]


def template_regex(template):
    """One regular expression per segment: `{name}` captures a whole (non-empty) segment,
    `{name}.svg` what precedes the literal suffix."""
    out = []
    for seg in segments(template):
        m = re.fullmatch(r"\{[^}]+\}(.*)", seg)
        out.append(re.compile(".+" + re.escape(m.group(1))) if m else re.compile(re.escape(seg)))
    return out


class Checker:
    """The document, its path templates and a cache of one validator per schema."""

    def __init__(self, document=None):
        self.document = document if document is not None else load_document()
        self.templates = [(t, template_regex(t)) for t in self.document["paths"]]
        self.validators = {}
        self.seen = set()  # (method, template, status) of every response checked

    def match(self, path):
        parts = segments(path)
        for template, regexes in self.templates:
            if len(regexes) == len(parts) and all(r.fullmatch(p) for r, p in zip(regexes, parts)):
                return template
        return None

    def validator(self, schema_pointer):
        if schema_pointer not in self.validators:
            # the document itself is the root schema, so that every "#/components/..." resolves
            root = dict(self.document)
            root["$ref"] = schema_pointer
            self.validators[schema_pointer] = jsonschema.Draft202012Validator(root)
        return self.validators[schema_pointer]

    def resolve(self, obj, where):
        """A response object and its pointer, following one `$ref`."""
        if "$ref" in obj:
            ref = obj["$ref"]
            node = self.document
            for key in ref[2:].split("/"):
                node = node[key.replace("~1", "/").replace("~0", "~")]
            return node, ref[2:].split("/")
        return obj, where

    def check(self, method, target, status, headers, body):
        path = target.split("?", 1)[0]
        template = self.match(path)
        label = "%s %s -> %d" % (method, target[:120], status)
        if template is None:
            responses = self.document["x-unrouted-responses"]["unknown-path"]
            where = ["x-unrouted-responses", "unknown-path"]
        elif method.lower() not in self.document["paths"][template]:
            responses = self.document["x-unrouted-responses"]["other-method"]
            where = ["x-unrouted-responses", "other-method"]
        else:
            responses = self.document["paths"][template][method.lower()]["responses"]
            where = ["paths", template, method.lower(), "responses"]
        self.seen.add((method.upper(), template, status))
        key = str(status)
        if key not in responses:
            return ["%s: status %d is not documented for %s" % (label, status,
                                                               template or "an unknown path")]
        response, where = self.resolve(responses[key], where + [key])
        content = response.get("content", {})
        content_type = {k.lower(): v for k, v in headers.items()}.get("content-type", "")
        media = content_type.split(";", 1)[0].strip().lower()
        if not content:
            return [] if not body else ["%s: a body where the document describes none" % label]
        if media not in content:
            return ["%s: Content-Type %r is not one of %s" % (label, content_type, sorted(content))]
        if media != "application/json" or "schema" not in content[media]:
            return []
        try:
            value = json.loads(body)
        except ValueError as e:
            return ["%s: the body is not JSON (%s): %r" % (label, e, body[:200])]
        validator = self.validator(pointer(*where, "content", media, "schema"))
        problems = []
        for error in sorted(validator.iter_errors(value), key=lambda e: list(e.absolute_path))[:5]:
            detail = jsonschema.exceptions.best_match([error]) if error.context else error
            problems.append("%s: body at /%s: %s" % (
                label, "/".join(str(p) for p in detail.absolute_path), detail.message[:300]))
        return problems


_CHECKER = None


def check_response(method, target, status, headers, body):
    """The problems of one response (the module's shared Checker)."""
    global _CHECKER
    if _CHECKER is None:
        _CHECKER = Checker()
    return _CHECKER.check(method, target, status, headers, body)
