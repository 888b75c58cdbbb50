"""The Dask client of a sweep: a private LocalCluster, or an existing scheduler by address.

The LocalCluster is closed to everyone but this process: TLS with certificates generated for
this run (``distributed.security.Security.temporary()``: the scheduler, the workers and the
client share one in-memory key; a client without it cannot connect), every listener on
127.0.0.1, no dashboard and no HTTP routes.

A ``--scheduler`` address is probed first with a bound on the whole exchange (connect, Dask's
handshake, an ``identity`` request): a closed port, a peer that never answers, or one that
sends something other than Dask's protocol ends after at most CONNECT_S seconds in a SpecError
naming the address (dask's own Client retries a refused port until its timeout and waits for a
silent peer's handshake without one; a garbage length prefix makes it allocate exabytes).
"""
from __future__ import annotations

import asyncio
import threading
from contextlib import ExitStack

from ..errors import SpecError

CONNECT_S = 3.0  # seconds for the whole probe of a silent --scheduler (a handshake takes milliseconds)
HOST = "127.0.0.1"
NO_HTTP_ROUTES = {"distributed.scheduler.http.routes": [], "distributed.worker.http.routes": []}


def local_client(stack: ExitStack, workers: int):
    """A Client on a new LocalCluster of ``workers`` processes (1 thread each), TLS-only with
    temporary certificates, listening on 127.0.0.1, no dashboard; closed with ``stack``."""
    import dask
    from dask.distributed import Client, LocalCluster
    from distributed.security import Security

    security = Security.temporary()  # require_encryption: the protocol is tls://
    # Dask's scheduler and workers always run an HTTP server (status pages and JSON, no
    # authentication): none of its routes, on a free loopback port (not 8787 of every sweep).
    # The nannies hand this config to their worker processes.
    with dask.config.set(NO_HTTP_ROUTES):
        cluster = stack.enter_context(LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, host=HOST, security=security,
            dashboard_address=None, worker_dashboard_address=None,
            scheduler_kwargs={"dashboard_address": f"{HOST}:0"}))
    return stack.enter_context(Client(cluster, security=security))


def remote_client(stack: ExitStack, address: str):
    """A Client on the scheduler at ``address``, after :func:`probe` found Dask there."""
    from dask.distributed import Client

    probe(address)
    try:
        # a scheduler answered: dask's usual patience for the rest (a busy one may be slow)
        return stack.enter_context(Client(address, timeout="30s"))
    except Exception as err:  # noqa: BLE001 - gone between the probe and now
        raise SpecError(f"--scheduler {_short(address)}: cannot connect ({_why(err)})") from None


def open_client(stack: ExitStack, workers: int, scheduler: str | None):
    _quiet_dask(stack)
    return remote_client(stack, scheduler) if scheduler else local_client(stack, workers)


def _quiet_dask(stack: ExitStack) -> None:
    """Dask's own warnings off for the sweep (restored when ``stack`` closes, after the cluster):
    'Worker process still alive after 4.0 seconds, killing' when a loaded machine is slow to end
    an idle worker at shutdown, 'Event loop was unresponsive' under load. Its errors still print;
    a failed candidate is a row of the results, not a log line."""
    import logging

    log = logging.getLogger("distributed")
    level = log.level
    stack.callback(log.setLevel, level)
    log.setLevel(max(level, logging.ERROR))


def probe(address: str, timeout: float = CONNECT_S) -> dict:
    """The scheduler's identity at ``address``; SpecError within ``timeout`` (+ a margin for
    thread start-up) if nothing there speaks Dask. Runs on its own event loop in a thread, so it
    works also where a loop is already running (a notebook)."""
    box: dict = {}

    def target():
        try:
            box["info"] = asyncio.run(asyncio.wait_for(_identity(address, timeout), timeout))
        except BaseException as err:  # noqa: BLE001 - reported by the caller's thread
            box["err"] = err

    th = threading.Thread(target=target, name="tot-scheduler-probe", daemon=True)
    th.start()
    th.join(timeout + 1.0)
    err = box.get("err")
    where = f"--scheduler {_short(address)}"
    if th.is_alive() or isinstance(err, (asyncio.TimeoutError, TimeoutError)):
        raise SpecError(f"{where}: no Dask scheduler answered within {timeout:g} s")
    if isinstance(err, _BadAddress):
        raise SpecError(f"{where}: not a scheduler address ({err}; e.g. tcp://host:8786)")
    if isinstance(err, _Unreachable):
        raise SpecError(f"{where}: cannot connect ({err})")
    if isinstance(err, _NotDask):
        raise SpecError(f"{where}: does not speak Dask's protocol ({err})")
    if err is not None:
        raise SpecError(f"{where}: probe failed ({_why(err)})")
    return box["info"]


class _NotDask(Exception):
    pass


class _BadAddress(Exception):
    pass


class _Unreachable(Exception):
    pass


async def _identity(address: str, timeout: float) -> dict:
    from distributed.comm import connect
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.comm.registry import get_backend
    from distributed.security import Security

    try:
        scheme, loc = parse_address(address, strict=False)
        get_backend(scheme)
        if scheme in ("tcp", "tls"):
            host, port = parse_host_port(loc)
    except (ValueError, TypeError) as err:
        raise _BadAddress(_why(err)) from None
    if scheme in ("tcp", "tls"):  # a refused port or an unknown host: say so now, not after the timeout
        try:
            _, writer = await asyncio.open_connection(host, port)
        except OverflowError as err:  # port > 65535
            raise _BadAddress(_why(err)) from None
        except OSError as err:
            raise _Unreachable(_why(err)) from None
        writer.close()
    try:  # TLS settings, if any, from dask's config (distributed.comm.tls.*), as Client(address) does
        args = Security().get_connection_args("client")
        # deserialize=False: nothing from an unverified peer is unpickled
        comm = await connect(address, timeout=timeout, deserialize=False, **args)
    except (asyncio.TimeoutError, asyncio.CancelledError):
        raise
    except Exception as err:  # noqa: BLE001 - OSError, CommClosedError, no TLS context, ...
        if isinstance(err, OSError) and "timed out" in str(err).lower():
            raise TimeoutError(str(err)) from None
        if scheme == "tcp":  # the port is open: what answered there broke Dask's handshake
            raise _NotDask(_why(err)) from None
        raise _Unreachable(_why(err)) from None
    try:
        await comm.write({"op": "identity", "reply": True})
        info = await comm.read()
    except (asyncio.TimeoutError, asyncio.CancelledError):
        raise
    except Exception as err:  # noqa: BLE001 - garbage: MemoryError, ValueError, struct.error ...
        raise _NotDask(_why(err)) from None
    finally:
        comm.abort()
    if not isinstance(info, dict) or info.get("type") != "Scheduler":
        kind = info.get("type") if isinstance(info, dict) else type(info).__name__
        raise _NotDask(f"its identity is {_short(str(kind))}, not a Scheduler")
    return info


def _why(err: BaseException) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    return f"{type(err).__name__}: {text[:160]}"


def _short(x: str) -> str:
    r = repr(x)
    return r if len(r) <= 80 else r[:80] + "..."


__all__ = ["CONNECT_S", "local_client", "open_client", "probe", "remote_client"]
