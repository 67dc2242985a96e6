"""The errors a granulard call raises, one type per kind of answer.

Every error carries the HTTP status, the API's error code (``"not_found"``,
``"invalid_spec"``, ...) and, for bad input, the field it names (``"analysis.f_cut"``).
"""


class GranularError(Exception):
    """Base of every error of this package."""

    def __init__(self, message, status=None, code=None, field=None):
        super().__init__(message)
        self.message = message
        self.status = status
        self.code = code
        self.field = field


class ConnectionFailed(GranularError):
    """granulard could not be reached, or the connection broke."""


class BadRequest(GranularError):
    """400: the request (a study spec, a query, a parameter) is invalid; ``field`` names it."""


class Unauthorized(GranularError):
    """401: a valid bearer token is required (Client(url, token=...), GRANCTL_TOKEN, or the
    daemon's DATA/token through data_dir= / GRANULAR_DATA_DIR)."""


class Forbidden(GranularError):
    """403: not allowed at all (a query that is not a read-only SELECT; a request whose Host or
    Origin is not the daemon's own: bad_host, forbidden_origin)."""


class QuotaExceeded(GranularError):
    """429 quota_exceeded: a study asks more threads per job, or would queue more
    particle-steps, than the daemon's quotas allow; the message names both numbers."""


class NotFound(GranularError):
    """404: no such job, study, plot or log."""


class Conflict(GranularError):
    """409: not in a state that allows it (results of a failed job, cancelling an ended one)."""


class ServerError(GranularError):
    """5xx: the server failed; its log says why."""


class JobFailed(GranularError):
    """Study.wait / Job.wait: a job ended failed or cancelled."""


_BY_STATUS = {400: BadRequest, 401: Unauthorized, 403: Forbidden, 404: NotFound, 409: Conflict,
              429: QuotaExceeded}


def error_for(status, body):
    """The exception for an HTTP error answer whose body is the API's error JSON (or text)."""
    import json

    code = field = None
    message = body.decode("utf-8", "replace").strip() if isinstance(body, bytes) else str(body)
    try:
        error = json.loads(message)["error"]
        code, field = error.get("code"), error.get("field")
        message = error.get("message", message)
    except (ValueError, KeyError, TypeError):
        pass
    kind = _BY_STATUS.get(status)
    if kind is None:
        kind = ServerError if status >= 500 else GranularError
    return kind(f"HTTP {status}: {message or 'no message'}", status=status, code=code, field=field)
