"""``--scheduler`` at an address where no Dask scheduler answers: one line naming it, within the limit.

Issue 28 item 6: an SSH banner gave ``_ArrayMemoryError: Unable to allocate 2.82
EiB`` (the client read the banner as a frame length), an HTTP server hung past
150 s, a closed port took a fixed 20 s, and ``experiment`` left a CSV with only
its header.
"""

from __future__ import annotations

import json
import socket
import threading
import time

import pytest

from milp_topo.cli.main import main
from milp_topo.generators.patterns import make_instance

pytest.importorskip("distributed")


class _Server:
    """A local TCP server that answers every connection with ``banner`` (``b""``: silence)."""

    def __init__(self, banner: bytes):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.banner = banner
        self.conns: list[socket.socket] = []
        threading.Thread(target=self._serve, daemon=True).start()

    @property
    def address(self) -> str:
        return f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"

    def _serve(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(conn)
            if self.banner:
                conn.sendall(self.banner)

    def close(self) -> None:
        for c in self.conns:
            c.close()
        self.sock.close()


def _closed_port() -> str:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return f"tcp://127.0.0.1:{port}"


@pytest.fixture
def instance_file(tmp_path):
    path = tmp_path / "u6.json"
    path.write_text(json.dumps(make_instance("uniform", 6, seed=1, hmax=2).to_dict()))
    return str(path)


@pytest.mark.parametrize(
    "kind, words",
    [("ssh", "not a Dask scheduler"), ("http", "sent no Dask handshake"), ("closed", "cannot reach")],
)
def test_solve_best_root_refuses_in_one_line_within_the_limit(instance_file, capsys, kind, words):
    server = None
    if kind == "closed":
        address = _closed_port()
    else:
        server = _Server(b"SSH-2.0-OpenSSH_9.6p1 Ubuntu-3ubuntu13\r\n" if kind == "ssh" else b"")
        address = server.address
    try:
        t = time.perf_counter()
        code = main(["solve", instance_file, "--root", "best", "--scheduler", address, "--time-limit", "5"])
        took = time.perf_counter() - t
    finally:
        if server:
            server.close()
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and words in err and address in err, err
    assert took < 5 + 3  # within the limit (the slack is for shared cores); a closed port took 21 s before


def test_experiment_leaves_no_header_only_file(tmp_path, capsys):
    server = _Server(b"SSH-2.0-OpenSSH_9.6\r\n")
    out = tmp_path / "fig1.csv"
    try:
        code = main(
            ["experiment", "fig1", "--out", str(out), "--sizes", "3", "--instances", "1", "--scheduler", server.address]
        )
    finally:
        server.close()
    assert code == 2 and "not a Dask scheduler" in capsys.readouterr().err
    assert not out.exists()
