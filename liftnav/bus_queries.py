"""One answer to a bus query, or why there is none: nothing serves it (ServiceUnavailable), it is
served but too slow (ServiceTimeout), or the service refused the query itself (QueryRefused)."""

import time

import zenoh


class ServiceUnavailable(Exception):
    """A service did not answer on the bus."""


class ServiceTimeout(ServiceUnavailable):
    """A service is on the bus but did not answer within the query's timeout (a REST 504)."""


class QueryRefused(Exception):
    """A service answered that the query itself is wrong (its sentence is the message)."""


ZENOH_TIMEOUT = "Timeout"  # the error reply Zenoh itself gives a query nobody answered in time


def query_one(session: zenoh.Session, selector: str, payload: bytes | None, timeout_s: float, what: str) -> bytes:
    """The first ok reply's payload; raises as the module says, `what` naming the service."""
    refusal = None
    started = time.monotonic()
    for reply in session.get(selector, payload=payload, timeout=timeout_s):
        if reply.ok is not None:
            return reply.ok.payload.to_bytes()
        refusal = reply.err.payload.to_string()
    waited_s = time.monotonic() - started
    timed_out = waited_s >= 0.9 * timeout_s
    if refusal is not None and not (timed_out and refusal == ZENOH_TIMEOUT):
        raise QueryRefused(refusal)
    if not timed_out:  # the bus ended the query at once: nothing serves it
        raise ServiceUnavailable(f"no {what} is running: nothing on the bus serves {selector.split('?')[0]}")
    raise ServiceTimeout(f"the {what} did not answer within {timeout_s:.1f} s")
