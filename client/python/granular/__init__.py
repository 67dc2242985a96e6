"""granular: the Python client of granulard.

    import granular
    client = granular.Client("http://127.0.0.1:8470")
    study = client.submit("client/examples/quickstart-study.json").wait()
    contacts = study.jobs()[0].contacts()      # a NumPy structured array
"""

from .client import CONTACT_DTYPE, PARTICLE_DTYPE, Client, Job, Study
from .errors import (BadRequest, Conflict, ConnectionFailed, Forbidden, GranularError, JobFailed,
                     NotFound, ServerError, Unauthorized)

__version__ = "0.2.0"

__all__ = ["Client", "Study", "Job", "CONTACT_DTYPE", "PARTICLE_DTYPE", "GranularError",
           "BadRequest", "Unauthorized", "Forbidden", "NotFound", "Conflict", "ServerError",
           "ConnectionFailed", "JobFailed"]
