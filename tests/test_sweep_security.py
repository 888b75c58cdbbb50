"""The sweep's Dask cluster is private, and a bad --scheduler fails fast (issue 30).

- The LocalCluster that ``tot sweep`` starts speaks TLS with certificates generated for the run,
  listens on 127.0.0.1 only and has no dashboard: an outside client (plain, or TLS with its own
  generated certificates) can neither connect nor run code on a worker, while the sweep runs.
- A --scheduler where nothing speaks Dask (a closed port, a silent peer, a peer that writes
  garbage, a malformed address) ends in a one-line ``tot: error:`` with exit 2 within 10 s,
  never "internal error" (before: ~33 s then "OSError timed out"; "MemoryError 3.07 EiB").
"""
from __future__ import annotations

import socket
import struct
import subprocess
import sys
import textwrap
import threading
import time
from contextlib import ExitStack
from pathlib import Path

import pytest

from tot.errors import SpecError
from tot.sweep import base_spec, parse_param, run_sweep
from tot.sweep.cluster import CONNECT_S, local_client, probe

ROOT = Path(__file__).resolve().parent.parent
SYS2 = ROOT / "problems" / "fig2_system2.yaml"
LIMIT_S = 10.0  # the bound on a failing --scheduler, end to end

ATTACK = textwrap.dedent("""
    import sys
    from pathlib import Path
    from distributed import Client
    from distributed.security import Security

    address, mode, marker = sys.argv[1:4]
    def pwn():
        Path(marker).write_text("ran")
        return "ran"
    kw = {"security": Security.temporary()} if mode == "own-tls" else {}
    try:
        with Client(address, timeout="3s", **kw) as c:
            print("CONNECTED", c.submit(pwn, pure=False).result(timeout=5))
    except Exception as err:
        print("REFUSED", type(err).__name__)
""")


@pytest.fixture(scope="module")
def secured():
    """The client and cluster the sweep opens for itself (one worker)."""
    with ExitStack() as stack:
        client = local_client(stack, 1)
        yield client


def _attack(address: str, mode: str, marker: Path) -> str:
    p = subprocess.run([sys.executable, "-c", ATTACK, address, mode, str(marker)], capture_output=True,
                       text=True, timeout=60)
    return p.stdout.strip()


ROUTES = ("/health", "/json/identity.json", "/info/main/workers.html", "/metrics", "/status")


def _http_codes(port: int) -> list[int]:
    import urllib.error
    import urllib.request

    codes = []
    for route in ROUTES:
        try:
            codes.append(urllib.request.urlopen(f"http://127.0.0.1:{port}{route}", timeout=10).status)
        except urllib.error.HTTPError as err:
            codes.append(err.code)
    return codes


def _listening(pids) -> list[tuple[str, int]]:
    import psutil

    out = []
    for pid in pids:
        proc = psutil.Process(pid)
        conns = proc.net_connections("inet") if hasattr(proc, "net_connections") else proc.connections("inet")
        out += [c.laddr[:2] for c in conns if c.status == psutil.CONN_LISTEN]
    return out


def test_local_cluster_is_tls_on_loopback_without_dashboard(secured):
    import os

    info = secured.scheduler_info()
    addresses = [secured.cluster.scheduler_address, *info["workers"]]
    assert len(addresses) == 2
    assert all(a.startswith("tls://127.0.0.1:") for a in addresses), addresses
    assert secured.security.require_encryption
    # every socket this process and the worker listen on is on the loopback interface
    pids = {os.getpid(), *secured.run(os.getpid).values()}
    socks = _listening(pids)
    assert len(socks) >= 5 and all(host == "127.0.0.1" for host, _ in socks), socks  # comms, nanny, HTTP
    # Dask's always-on HTTP servers (scheduler and worker) serve nothing, on a free port
    http = [info["services"]["dashboard"]] + [w["services"]["dashboard"] for w in info["workers"].values()]
    assert 8787 not in http
    for port in http:
        assert _http_codes(port) == [404] * len(ROUTES)


@pytest.mark.parametrize("mode", ["plain", "own-tls"])
def test_outside_client_cannot_connect_or_run_code(secured, mode, tmp_path):
    """Both the scheduler and the worker refuse: a plain client (tls:// and tcp:// to the same
    port) and one with TLS certificates of its own. The positive control: the sweep's own
    client runs the same function."""
    sched = secured.cluster.scheduler_address
    worker = next(iter(secured.scheduler_info()["workers"]))
    targets = [sched, worker] + ([sched.replace("tls://", "tcp://")] if mode == "plain" else [])
    for k, address in enumerate(targets):
        marker = tmp_path / f"pwned{k}"
        t0 = time.monotonic()
        out = _attack(address, mode, marker)
        assert out.startswith("REFUSED"), (address, out)
        assert not marker.exists()
        assert time.monotonic() - t0 < 30
    if mode == "plain":  # the control: the same attack on a plain LocalCluster (what tot had) runs its code
        from dask.distributed import LocalCluster

        with LocalCluster(n_workers=1, processes=False, threads_per_worker=1, protocol="tcp",
                          dashboard_address=None) as lc:
            out = _attack(lc.scheduler_address, mode, tmp_path / "control")
        assert out == "CONNECTED ran" and (tmp_path / "control").read_text() == "ran"
    marker = tmp_path / "own"
    assert secured.submit(Path.write_text, marker, "ran", pure=False).result(timeout=60) == 3
    assert marker.read_text() == "ran"


def test_sweep_runs_on_the_secured_cluster(secured, tmp_path):
    base = base_spec(SYS2)
    params = [parse_param("margin=0.6:1:2")]
    plain = run_sweep(base, params, tmp_path / "loop", grid=20, workers=0)
    got = run_sweep(base, params, tmp_path / "tls", grid=20, client=secured)
    assert got.complete and got.solved_now == 2 and got.counts["optimal"] == 2
    assert got.table.column("duration").to_pylist() == plain.table.column("duration").to_pylist()


# ----------------------------------------------------------------------------- --scheduler

class Peer:
    """A TCP server on 127.0.0.1 that does not speak Dask: ``http`` answers like a web server
    (its first 8 bytes read as a 3.07 EiB frame), ``huge`` announces a 1 GiB frame and stops,
    ``silent`` accepts and says nothing, ``close`` hangs up."""

    def __init__(self, mode: str):
        self.mode, self.conns = mode, []
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                c, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(c)
            try:
                if self.mode == "http":
                    c.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
                elif self.mode == "huge":
                    c.sendall(struct.pack("<Q", 1 << 30) + b"x" * 100)
                elif self.mode == "close":
                    c.close()
            except OSError:
                pass

    def close(self):
        self.sock.close()
        for c in self.conns:
            c.close()


def _closed_port() -> int:
    s = socket.create_server(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.mark.parametrize("mode,expect", [("http", "does not speak Dask's protocol"),
                                         ("huge", "no Dask scheduler answered within"),
                                         ("silent", "no Dask scheduler answered within"),
                                         # a peer that hangs up: dask's connect retries until its
                                         # timeout or fails the handshake first (a race): either line
                                         ("close", "does not speak Dask.s protocol|no Dask scheduler answered")])
def test_probe_refuses_peers_that_do_not_speak_dask(mode, expect):
    peer = Peer(mode)
    try:
        t0 = time.monotonic()
        with pytest.raises(SpecError, match=expect) as err:
            # a peer that answers (http, close) must be told apart from a silent one even on a
            # loaded machine: its bound is 3 s (the CLI's), the silent ones' 1 s
            bound = 1.0 if mode in ("huge", "silent") else 3.0
            probe(f"tcp://127.0.0.1:{peer.port}", timeout=bound)
        assert time.monotonic() - t0 < bound + 1.5  # the probe's bound plus the thread's join margin
        assert "\n" not in str(err.value) and str(peer.port) in str(err.value)
    finally:
        peer.close()


@pytest.mark.parametrize("address,expect", [("garbage", "not a scheduler address"),
                                            ("foo://127.0.0.1:1", "not a scheduler address"),
                                            ("tcp://127.0.0.1:99999", "not a scheduler address"),
                                            ("tcp://nonexistent.invalid:8786", "cannot connect"),
                                            (None, "cannot connect")])
def test_probe_refuses_bad_addresses_at_once(address, expect):
    address = address or f"tcp://127.0.0.1:{_closed_port()}"
    t0 = time.monotonic()
    with pytest.raises(SpecError, match=expect):
        probe(address)
    assert time.monotonic() - t0 < CONNECT_S  # refused, not timed out


def test_probe_finds_a_real_scheduler(secured):
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=0, dashboard_address="127.0.0.1:0") as lc:  # a plain tcp:// scheduler
        assert probe(lc.scheduler_address)["type"] == "Scheduler"
        # the control of the test above: Dask's default HTTP routes answer
        assert _http_codes(lc.scheduler.http_server.port)[:2] == [200, 200]


@pytest.mark.parametrize("mode", ["http", "silent", "closed"])
def test_cli_bad_scheduler_fails_in_one_line_within_10_s(mode, tmp_path):
    peer = None if mode == "closed" else Peer(mode)
    port = _closed_port() if peer is None else peer.port
    out = tmp_path / "out"
    try:
        t0 = time.monotonic()
        p = subprocess.run([sys.executable, "-m", "tot", "sweep", str(SYS2), "--param", "margin=0.5:1:2",
                            "--scheduler", f"tcp://127.0.0.1:{port}", "--out", str(out), "--no-plots"],
                           capture_output=True, text=True, timeout=60)
        wall = time.monotonic() - t0
    finally:
        if peer is not None:
            peer.close()
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tot: error: --scheduler"), p.stderr
    assert "internal error" not in p.stderr
    assert wall < LIMIT_S, wall
    assert not out.exists()  # nothing written
