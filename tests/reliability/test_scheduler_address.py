"""``--scheduler`` at an address where no Dask scheduler answers: a one-line error (exit status
2) within seconds, not a traceback after Dask's 30 s connect timeout, nor an attempt to allocate
exabytes for the reply of an HTTP server read as a frame length. (A real scheduler:
tests/studies/test_sweep_cluster.py.)"""

from __future__ import annotations

import contextlib
import http.server
import socket
import struct
import threading
import time
from collections.abc import Iterator

import pytest

from nibble.sweep import scheduler
from nibble.sweep.scheduler import TOTAL_TIMEOUT_S, SchedulerError, check_scheduler

SWEEP = ["--speeds-mph", "60", "--imbalances-g", "28", "--duration", "0.2", "--runup", "none"]


@contextlib.contextmanager
def _serving(kind: str) -> Iterator[int]:
    """A port on this machine where ``kind`` listens: an HTTP server, a listener that never
    says anything, one that greets as a Dask scheduler does (an 8-byte frame length first), or
    nobody (a port just freed)."""
    if kind == "http":
        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
        thread = threading.Thread(target=server.serve_forever, daemon=True)
        thread.start()
        try:
            yield server.server_address[1]
        finally:
            server.shutdown()
            server.server_close()
        return
    listener = socket.create_server(("127.0.0.1", 0))
    port = listener.getsockname()[1]
    if kind == "nobody":
        listener.close()
        yield port
        return

    def greet() -> None:
        with contextlib.suppress(OSError):
            connection, _ = listener.accept()
            with connection:
                connection.sendall(struct.pack("<Q", 96) + bytes(96))
                connection.recv(1)

    if kind == "scheduler":
        threading.Thread(target=greet, daemon=True).start()
    try:
        yield port  # "silent": the kernel accepts the connection, nobody ever writes
    finally:
        listener.close()


@pytest.mark.parametrize(
    ("kind", "phrase"),
    [("nobody", "nobody answers"), ("http", "not a Dask scheduler"), ("silent", "sends no Dask handshake")],
)
def test_a_sweep_on_an_address_without_a_scheduler_says_so_in_one_line(
    nibble_main, tmp_path, monkeypatch, kind, phrase
):
    # what the command says does not depend on how long it waited: a short wait for the greeting
    # here, the check's own 3 s in the next test
    monkeypatch.setattr(scheduler, "GREETING_TIMEOUT_S", 0.5)
    with _serving(kind) as port:
        started = time.monotonic()
        done = nibble_main(
            "sweep", "--scheduler", f"tcp://127.0.0.1:{port}", *SWEEP, "--out", tmp_path / "sweep"
        )
        took = time.monotonic() - started
    assert done.returncode == 2, done.output
    assert phrase in done.stderr and "Traceback" not in done.stderr, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert took < 60, took  # the command's start included; the check itself: the next test
    assert not (tmp_path / "sweep" / "cache").exists()


@pytest.mark.parametrize("kind", ["nobody", "http", "silent"])
def test_the_check_of_an_address_ends_within_its_bound(kind):
    with _serving(kind) as port:
        started = time.monotonic()
        with pytest.raises(SchedulerError):
            check_scheduler(f"127.0.0.1:{port}")
        assert time.monotonic() - started < TOTAL_TIMEOUT_S


def test_an_address_that_greets_as_a_scheduler_passes_the_check():
    with _serving("scheduler") as port:
        check_scheduler(f"tcp://127.0.0.1:{port}")


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:notaport", "tcp://:8786"])
def test_a_malformed_address_is_refused(address):
    with pytest.raises(SchedulerError, match="--scheduler"):
        check_scheduler(address)
