"""granular: the Python client of granulard.

    import granular
    client = granular.Client("http://127.0.0.1:8470")   # the token: see Client
    study = client.submit("client/examples/quickstart-study.json").wait()
    contacts = study.jobs()[0].contacts()      # a NumPy structured array
"""

from .client import CONTACT_DTYPE, PARTICLE_DTYPE, Client, Job, Study, find_token
from .errors import (BadRequest, Conflict, ConnectionFailed, Forbidden, GranularError, JobFailed,
                     NotFound, QuotaExceeded, ServerError, Unauthorized)

__version__ = "0.2.0"

__all__ = ["Client", "Study", "Job", "CONTACT_DTYPE", "PARTICLE_DTYPE", "find_token",
           "GranularError", "BadRequest", "Unauthorized", "Forbidden", "NotFound", "Conflict",
           "QuotaExceeded", "ServerError", "ConnectionFailed", "JobFailed"]
