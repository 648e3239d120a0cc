"""Reaching a Dask scheduler at an address a user typed: a one-line error within seconds when
nothing, or something else than a scheduler, answers there.

Dask's client alone waits 30 s for an address where nobody answers and then raises a traceback;
at a port that speaks another protocol (an HTTP server: the dashboard's port, say) it reads the
reply as a frame length and fails allocating exabytes. So the address is probed first with a
plain socket: it must accept a TCP connection within `CONNECT_TIMEOUT_S`, and then greet,
because a Dask scheduler sends its handshake as soon as it accepts (an 8-byte frame length
first, distributed.comm.tcp), before it reads anything, while an HTTP server waits for a request.
Only then does the client connect, with what is left of `TOTAL_TIMEOUT_S`.
"""

from __future__ import annotations

import contextlib
import socket
import struct
import time
from collections.abc import Iterator
from typing import Any
from urllib.parse import urlsplit

#: Seconds for the whole check and connection; for the TCP connection; for the scheduler's greeting.
TOTAL_TIMEOUT_S = 10.0
CONNECT_TIMEOUT_S = 4.0
GREETING_TIMEOUT_S = 3.0
#: A handshake is a small message; a larger "length" is text of another protocol read as one.
MAX_HANDSHAKE_BYTES = 1 << 20
#: The port of a Dask scheduler when the address names none.
DEFAULT_PORT = 8786


class SchedulerError(ValueError):
    """No Dask scheduler answers at an address; the message says what was found there."""


def _host_port(address: str) -> tuple[str, str, int]:
    """(scheme, host, port) of ``tcp://host:port``, ``host:port`` or ``tls://...``."""
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        port = parts.port or DEFAULT_PORT
    except ValueError:
        raise SchedulerError(f"--scheduler {address}: the port must be a number from 0 to 65535") from None
    if not parts.hostname:
        raise SchedulerError(f"--scheduler {address}: expected tcp://host:port")
    return parts.scheme, parts.hostname, port


def _greeting(sock: socket.socket, where: str) -> None:
    """The first 8 bytes the peer sends: a plausible Dask frame length, or SchedulerError."""
    sock.settimeout(GREETING_TIMEOUT_S)
    data = b""
    try:
        while len(data) < 8:
            part = sock.recv(8 - len(data))
            if not part:
                raise SchedulerError(
                    f"{where} closed the connection without a Dask handshake: not a Dask scheduler"
                )
            data += part
    except TimeoutError:
        raise SchedulerError(
            f"{where} accepts connections but sends no Dask handshake within {GREETING_TIMEOUT_S:g} s: not a"
            " Dask scheduler (an HTTP server, say; a scheduler listens on its own port, 8786 by default)"
        ) from None
    (length,) = struct.unpack("<Q", data)
    if length > MAX_HANDSHAKE_BYTES:
        raise SchedulerError(f"{where} answers {data!r}, not a Dask handshake: not a Dask scheduler")


def check_scheduler(address: str) -> None:
    """SchedulerError (one line) unless a Dask scheduler greets at ``address`` (see the module
    docstring; addresses of other transports than TCP are left to Dask)."""
    scheme, host, port = _host_port(address)
    if scheme not in ("tcp", "tls"):
        return
    where = f"--scheduler {address}"
    try:
        sock = socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S)
    except socket.gaierror as error:
        raise SchedulerError(f"{where}: unknown host {host} ({error.strerror})") from None
    except TimeoutError:
        raise SchedulerError(
            f"{where}: no answer within {CONNECT_TIMEOUT_S:g} s (no machine there, or a firewall drops it)"
        ) from None
    except OSError as error:
        raise SchedulerError(f"{where}: nobody answers ({error.strerror or error})") from None
    with sock:
        if scheme == "tcp":  # TLS: the server waits for the client's hello, nothing to read first
            _greeting(sock, where)


@contextlib.contextmanager
def connect_client(address: str) -> Iterator[Any]:
    """A ``distributed.Client`` on the scheduler at ``address``, or SchedulerError within
    `TOTAL_TIMEOUT_S`."""
    from distributed import Client

    started = time.monotonic()
    check_scheduler(address)
    left = max(1.0, TOTAL_TIMEOUT_S - (time.monotonic() - started))
    try:
        client = Client(address, timeout=f"{left:.1f}s")
    except (OSError, TimeoutError) as error:
        raise SchedulerError(f"--scheduler {address}: cannot connect ({error})") from None
    with client:
        yield client
