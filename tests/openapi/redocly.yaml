# redocly lint of server/http/openapi.json (CTest openapi.lint): the strict recommended set, in
# which every warning is an error, with two rules off.
extends:
  - recommended-strict
rules:
  # the repository is not published under a licence, so the document names none
  info-license: off
  # components.responses.MethodNotAllowed is referenced from x-unrouted-responses (what the router
  # answers to a method a path does not take), which the rule does not follow
  no-unused-components: off
