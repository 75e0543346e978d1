"""What every service's __main__ does around its run loop: logging, settings, signals, the session
(torch's threads are set where torch is used: services/planner/spline_optimizer.py)."""

import logging
import os
import signal
import threading

from liftnav.memory_probe import install_if_asked


class Unusable(Exception):
    """Settings that validate but that this machine cannot honour (a GPU it lacks, a model it
    cannot load): run_service logs the sentence and exits 2, without a traceback."""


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
    try:
        settings = settings_type()
    except ValidationError as exc:  # the values left out: a setting may hold a secret
        problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors(include_input=False))
        logging.getLogger(name).error("invalid settings (environment variables with its prefix): %s", problems)
        raise SystemExit(2) from None
    stop = stop_event_on_signals()
    session = open_session(settings.zenoh)
    try:
        service_type(settings, session).run(stop)
    except Unusable as exc:  # valid settings this machine cannot honour: a sentence, not a traceback
        logging.getLogger(name).error("cannot start: %s", exc)
        raise SystemExit(2) from None
    finally:
        session.close()
