"""What every service's __main__ does around its run loop: logging, settings, signals, the session
(torch's threads are set where torch is used: services/planner/spline_optimizer.py)."""

import logging
import os
import signal
import threading

from liftnav.memory_probe import install_if_asked

# A service that exits with this code could not start with its settings on this machine: its last
# log line says why in a sentence ("cannot start: ..." or "invalid settings ..."), and starting it
# again unchanged would fail the same way, so the supervisor does not (liftnav/supervision.py).
CANNOT_START_EXIT_CODE = 2


class Unusable(Exception):
    """Settings that validate but that this machine cannot honour (a GPU it lacks, a model it
    cannot load, a port another program holds): run_service logs the sentence and exits
    CANNOT_START_EXIT_CODE, without a traceback."""


def configure_logging(service: str) -> None:
    level = os.environ.get("LIFTNAV_LOG_LEVEL", "INFO").upper()
    logging.basicConfig(level=level, format=f"%(asctime)s {service} %(levelname)s %(name)s: %(message)s")


def handle_safely(handler, item, *, what: str) -> bool:
    """Runs handler(item); an unexpected exception is logged with its traceback and the item
    dropped, so one bad input never ends a service. True when it succeeded."""
    try:
        handler(item)
        return True
    except Exception:
        logging.getLogger(__name__).exception("failed to handle %s; dropped it", what)
        return False


def stop_event_on_signals() -> threading.Event:
    """An event set by SIGTERM or SIGINT, so run loops end and sessions close cleanly."""
    stop = threading.Event()

    def on_signal(signum, _frame):
        logging.getLogger(__name__).info("signal %d: stopping", signum)
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    return stop


def run_service(name: str, settings_type, service_type) -> None:
    """The body of every `python -m services.<name>`: settings, logging, session, run, close."""
    from pydantic import ValidationError

    from liftnav.bus import open_session  # zenoh is imported by services only, not by algorithm code

    configure_logging(name)
    install_if_asked()
    log = logging.getLogger(name)
    prefix = settings_type.model_config.get("env_prefix", "")
    try:
        settings = settings_type()
    except ValidationError as exc:  # the values left out: a setting may hold a secret
        problems = "; ".join(_problem(e) for e in exc.errors(include_input=False))
        log.error("invalid settings (environment variables %s*): %s", prefix, problems)
        raise SystemExit(CANNOT_START_EXIT_CODE) from None
    stop = stop_event_on_signals()
    try:
        session = open_session(settings.zenoh)
    except Exception as exc:  # an endpoint another process listens on, a router's bad address
        log.error("cannot start: its bus session did not open (%s; listen %s, connect %s): change "
                  "%sZENOH__LISTEN or %sZENOH__CONNECT", exc, settings.zenoh.listen, settings.zenoh.connect,
                  prefix, prefix)  # fmt: skip
        raise SystemExit(CANNOT_START_EXIT_CODE) from None
    try:
        service_type(settings, session).run(stop)
    except Unusable as exc:  # valid settings this machine cannot honour: a sentence, not a traceback
        log.error("cannot start: %s", exc)
        raise SystemExit(CANNOT_START_EXIT_CODE) from None
    except Exception as exc:  # a bug: the traceback for whoever mends it, then one sentence, last
        log.exception("unexpected error")
        log.error("stopped by an unexpected error: %s: %s (its traceback is above)", type(exc).__name__, exc)
        raise SystemExit(1) from None
    finally:
        session.close()


def _problem(error: dict) -> str:
    """One of pydantic's errors as words: the setting, then what is wrong with it."""
    message = error["msg"].removeprefix("Value error, ")
    where = ".".join(map(str, error["loc"]))
    return f"{where}: {message}" if where else message
