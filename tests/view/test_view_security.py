"""What the viewer's server accepts (issue 22): Host, Origin, the session's token, the content
type, the body's size, time and nesting, the HTTP version, the work a run may ask for, and a
run stopped when its client goes.

Everything goes through real HTTP to a server on 127.0.0.1 (raw sockets, so that the exact
bytes a browser or an attacker sends are what is tested), except the checks of pure functions
(:class:`~swarmcomm.view.guard.Guard`'s Host parsing, the JSON depth scan, the bounds of
:func:`~swarmcomm.view.params.run_request`). Every socket has a timeout; every wait is bounded.
"""

from __future__ import annotations

import json
import re
import socket
import time

import pytest

from swarmcomm.errors import ConfigError
from swarmcomm.view.guard import MAX_BODY, TOKEN_HEADER, Guard, json_depth_ok
from swarmcomm.view.params import (
    MAX_AGENT_FRAMES,
    MAX_AGENT_STEPS,
    MAX_ENTITIES,
    SLIDERS,
    run_request,
)

from .conftest import LiveServer

BODY_TIMEOUT = 1.0  # s: the live server's, short so that the slow-body tests are quick


@pytest.fixture(scope="module")
def server():
    pytest.importorskip("starlette", reason="the viewer needs starlette (pip install .[view])")
    pytest.importorskip("uvicorn", reason="the viewer needs uvicorn (pip install .[view])")
    live = LiveServer({"task": "flock", "model": "metric", "N": 30, "steps": 20, "seed": 1},
                      body_timeout=BODY_TIMEOUT)
    # one run first: the kernels' compilation is not what the timed tests time
    assert http(live, "POST", "/api/run", SMALL).status == 200
    yield live
    live.stop()


class Answer:
    """An HTTP answer read from a raw socket: status, headers (lower-case names), body, and
    the seconds from the first byte sent to the connection's end."""

    def __init__(self, raw: bytes, seconds: float) -> None:
        head, _, self.body = raw.partition(b"\r\n\r\n")
        lines = head.decode("latin-1").split("\r\n")
        self.status = int(lines[0].split()[1]) if lines[0].startswith("HTTP/") else 0
        self.headers = {k.strip().lower(): v.strip()
                        for k, _, v in (line.partition(":") for line in lines[1:])}
        self.seconds = seconds

    def json(self) -> dict:
        return json.loads(self.body)


def exchange(port: int, data: bytes, *, timeout: float = 120.0, then=None) -> Answer:
    """Send ``data`` to 127.0.0.1:``port`` (then call ``then(sock)``, which may send more) and
    read until the server closes the connection or ``timeout`` s pass."""
    t0 = time.monotonic()
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as sock:
        sock.sendall(data)
        if then is not None:
            then(sock)
        out = b""
        while time.monotonic() - t0 < timeout:
            try:
                chunk = sock.recv(65536)
            except TimeoutError:
                break
            if not chunk:
                break
            out += chunk
    return Answer(out, time.monotonic() - t0)


def http(server, method: str, path: str, body: bytes = b"", *, host: str | None = None,
         headers: dict[str, str] | None = None, version: str = "HTTP/1.1",
         token: bool = True, json_type: bool = True, timeout: float = 120.0) -> Answer:
    """One request as raw bytes: by default as the page sends it (Host 127.0.0.1:port, the
    token, a JSON content type for a body), and the connection closed after the answer."""
    lines = [f"{method} {path} {version}"]
    if host is not False:
        lines.append(f"Host: {host or f'127.0.0.1:{server.port}'}")
    if token:
        lines.append(f"{TOKEN_HEADER}: {server.token}")
    if body and json_type:
        lines.append("Content-Type: application/json")
    if body or method == "POST":
        lines.append(f"Content-Length: {len(body)}")
    lines += [f"{k}: {v}" for k, v in (headers or {}).items()]
    lines.append("Connection: close")
    return exchange(server.port, ("\r\n".join(lines) + "\r\n\r\n").encode() + body,
                    timeout=timeout)


def status(server) -> dict:
    return http(server, "GET", "/api/status").json()


SMALL = json.dumps({"N": 20, "steps": 5}).encode()


# ------------------------------------------------------------------ Host (DNS rebinding)
def test_foreign_host_is_refused(server):
    port = server.port
    for host in ("evil.example.com", f"evil.example.com:{port}", f"127.0.0.1:{port + 1}",
                 "127.0.0.1", f"127.0.0.1.evil.example.com:{port}", f"localhost:{port}@evil"):
        a = http(server, "GET", "/", host=host)
        assert a.status == 421 and "Host" in a.json()["error"], (host, a.status, a.body)
        a = http(server, "POST", "/api/run", SMALL, host=host)
        assert a.status == 421, host
    for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"LocalHost:{port}",
                 f"[::1]:{port}"):
        assert http(server, "GET", "/", host=host).status == 200, host
    a = http(server, "GET", "/", host=False, version="HTTP/1.0")  # 1.0 may omit Host
    assert a.status == 400 and "Host" in a.json()["error"]


@pytest.mark.parametrize("host,ok", [
    ("127.0.0.1:8765", True), ("localhost:8765", True), ("[::1]:8765", True),
    ("[0:0::1]:8765", True), ("lab.example.org:8765", True), ("LAB.example.org:8765", True),
    ("10.0.0.5:8765", True),  # the address the connection came in on
    ("127.0.0.1:8766", False), ("127.0.0.1", False), ("localhost", False),
    ("::1:8765", False), ("[::1", False), ("evil.example.com:8765", False),
    ("127.0.0.1:port", False), ("127.0.0.1:99999999", False), (":8765", False),
    ("lab.example.org.:8765", False), ("127.0.0.1:8765, evil.example.com", False),
])
def test_guard_host_names(host, ok):
    guard = Guard(None, token="t", hosts=["lab.example.org"])
    scope = {"type": "http", "http_version": "1.1", "method": "GET", "path": "/",
             "server": ("10.0.0.5", 8765), "headers": [(b"host", host.encode())]}
    refusal = guard.check(scope)
    assert (refusal is None) == ok, refusal
    if not ok:
        assert refusal[0] in (400, 421)


def test_guard_port_80_and_repeated_host():
    guard = Guard(None, token="t")
    scope = {"type": "http", "http_version": "1.1", "method": "GET", "path": "/",
             "server": ("127.0.0.1", 80), "headers": [(b"host", b"localhost")]}
    assert guard.check(scope) is None  # no port: 80
    scope["headers"] = [(b"host", b"localhost"), (b"host", b"evil.example.com")]
    assert guard.check(scope)[0] == 421


# ------------------------------------------------------------------ token, origin, content type
def test_page_carries_the_token_and_safe_headers(server):
    a = http(server, "GET", "/", token=False)
    assert a.status == 200 and server.token.encode() in a.body
    assert a.headers["x-frame-options"] == "DENY"
    assert "frame-ancestors 'none'" in a.headers["content-security-policy"]
    assert a.headers["cache-control"] == "no-store"
    assert len(server.token) >= 32
    other = LiveServer({"N": 10, "steps": 5})  # another session: another token
    try:
        assert other.token != server.token
    finally:
        other.stop()


def test_api_requires_the_token(server):
    before = dict(server.runner.counts)
    for method, path, body in [("GET", "/api/status", b""), ("POST", "/api/run", SMALL),
                               ("GET", "/api/links?run=1&model=metric&start=0&stop=1", b"")]:
        a = http(server, method, path, body, token=False)
        assert a.status == 403 and TOKEN_HEADER in a.json()["error"], (path, a.body)
        a = http(server, method, path, body, token=False,
                 headers={TOKEN_HEADER: server.token + "x"})
        assert a.status == 403, path
    assert server.runner.counts == before  # no run was started
    a = http(server, "POST", "/api/run", SMALL)
    assert a.status == 200 and a.json()["N"] == 20


def test_cross_origin_post_is_refused(server):
    before = dict(server.runner.counts)
    # what any web page can send without a preflight: a text/plain POST, no custom header
    a = http(server, "POST", "/api/run", SMALL, token=False, json_type=False,
             headers={"Content-Type": "text/plain", "Origin": "http://evil.example.com"})
    assert a.status == 403
    # even with the token: the wrong content type, a foreign or a null origin
    a = http(server, "POST", "/api/run", SMALL, json_type=False,
             headers={"Content-Type": "text/plain;charset=UTF-8"})
    assert a.status == 415 and "application/json" in a.json()["error"]
    a = http(server, "POST", "/api/run", SMALL, json_type=False)
    assert a.status == 415
    for origin in ("http://evil.example.com", "null", f"https://127.0.0.1:{server.port}",
                   f"http://localhost:{server.port}"):  # Host is 127.0.0.1: another origin
        a = http(server, "POST", "/api/run", SMALL, headers={"Origin": origin})
        assert a.status == 403 and "cross-origin" in a.json()["error"], origin
    assert server.runner.counts == before
    a = http(server, "POST", "/api/run", SMALL,
             headers={"Origin": f"http://127.0.0.1:{server.port}"})
    assert a.status == 200
    a = http(server, "POST", "/api/run", SMALL, json_type=False,
             headers={"Content-Type": "application/json; charset=utf-8"})
    assert a.status == 200


def test_get_never_starts_a_run(server):
    before = dict(server.runner.counts)
    a = http(server, "GET", "/api/run?N=20&steps=5")  # an <img src=...> would send this
    assert a.status == 405
    assert server.runner.counts == before


# ------------------------------------------------------------------ HTTP version
def test_http_version(server):
    for version in ("HTTP/9.9", "HTTP/2.0", "HTTP/0.9", "HTTP/1.2"):
        a = http(server, "GET", "/", version=version)
        assert a.status == 505 and "version" in a.json()["error"], (version, a.body)
    assert http(server, "GET", "/", version="HTTP/1.0").status == 200
    assert http(server, "GET", "/", version="HTTP/1.1").status == 200


# ------------------------------------------------------------------ bodies
def _post_head(server, extra: str) -> bytes:
    return (f"POST /api/run HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\n"
            f"{TOKEN_HEADER}: {server.token}\r\nContent-Type: application/json\r\n"
            f"{extra}\r\n").encode()


def test_huge_bodies_are_refused_at_once(server):
    # a Content-Length of 10^20 and no body: refused at once (h11 refuses so long a number;
    # a length over the limit is refused before any body is read)
    for length, codes in [(10**20, {400, 413}), (MAX_BODY + 1, {413}), (10**9, {413})]:
        a = exchange(server.port, _post_head(server, f"Content-Length: {length}\r\n"),
                     timeout=5)
        assert a.status in codes and a.seconds < 2, (length, a.status, a.seconds)
    # a chunked body with no length: counted as it arrives
    chunk = b"[" * 0x8000
    body = b"".join(b"8000\r\n" + chunk + b"\r\n" for _ in range(3))
    a = exchange(server.port, _post_head(server, "Transfer-Encoding: chunked\r\n") + body,
                 timeout=5)
    assert a.status == 413 and a.seconds < 2 and a.headers.get("connection") == "close"
    # the 100,000 nested brackets: over the size limit
    a = http(server, "POST", "/api/run", b"[" * 100_000, timeout=5)
    assert a.status == 413


def test_deeply_nested_json_is_a_400(server):
    for body in (b"[" * 60_000, b"[" * 30_000 + b"]" * 30_000, b'{"N": ' + b"[" * 20 + b"1"
                 + b"]" * 20 + b"}"):
        a = http(server, "POST", "/api/run", body, timeout=5)
        assert a.status == 400 and "nests too deeply" in a.json()["error"], a.body[:200]
    a = http(server, "POST", "/api/run", json.dumps({"N": 20, "steps": 5, "task": "[[[[[[[[["
                                                     "[[[[" * 3}).encode())
    assert a.status == 400 and "unknown task" in a.json()["error"]  # brackets in a string


def test_json_depth_scan():
    assert json_depth_ok(b'{"a": [[1]]}') and json_depth_ok(b"[" * 8 + b"]" * 8)
    assert not json_depth_ok(b"[" * 9)
    assert json_depth_ok(b'["' + b"[" * 50 + b'"]')  # inside a string
    assert json_depth_ok(b'["\\"' + b"[" * 50 + b'"]')  # an escaped quote keeps the string
    assert not json_depth_ok(b'["\\\\"' + b",[" * 50 + b"]")  # an escaped backslash ends it


def test_endless_bodies_time_out(server):
    # a body that never comes (fewer bytes than Content-Length) or trickles in forever
    a = exchange(server.port, _post_head(server, "Content-Length: 1000\r\n") + b'{"N": ',
                 timeout=BODY_TIMEOUT + 5)
    assert a.status == 408 and BODY_TIMEOUT - 0.2 < a.seconds < BODY_TIMEOUT + 3, a.seconds
    assert a.headers.get("connection") == "close"

    def trickle(sock):
        deadline = time.monotonic() + BODY_TIMEOUT + 3
        while time.monotonic() < deadline:
            try:
                sock.sendall(b"1\r\n \r\n")
            except OSError:  # the server answered and closed
                return
            time.sleep(0.1)

    a = exchange(server.port, _post_head(server, "Transfer-Encoding: chunked\r\n"),
                 timeout=BODY_TIMEOUT + 5, then=trickle)
    assert a.status == 408, a.body[:200]
    assert status(server)["running"] is False  # no run was started


# ------------------------------------------------------------------ the work bounded
def test_work_per_request_is_bounded(server):
    for body, field in [({"N": 5000, "steps": 20_000}, "steps"),
                        ({"N": 2001, "steps": 2000}, "steps"),
                        ({"N": 2000, "steps": 2000, "stride": 1}, "stride"),
                        ({"task": "targets", "N_t": MAX_ENTITIES + 1}, "N_t"),
                        ({"task": "goal", "N_o": MAX_ENTITIES + 1, "obstacle_radius": 1}, "N_o")]:
        a = http(server, "POST", "/api/run", json.dumps(body).encode())
        out = a.json()
        assert a.status == 400 and out["field"] == field and f"'{field}'" in out["error"], out
    with pytest.raises(ConfigError, match="agent-iterations") as err:
        run_request({"N": 2000, "steps": MAX_AGENT_STEPS // 2000 + 1})
    assert err.value.field == "steps"
    run_request({"N": 2000, "steps": MAX_AGENT_STEPS // 2000})
    with pytest.raises(ConfigError, match="a stride of at least") as err:
        run_request({"N": 1000, "steps": 4000, "stride": 1})
    least = int(re.search(r"at least (\d+)", str(err.value)).group(1))
    run_request({"N": 1000, "steps": 4000, "stride": least})  # the stride it names is enough
    assert 1000 * (4000 // least + 2) <= MAX_AGENT_FRAMES + 1000


def test_links_per_request_are_bounded(server):
    from swarmcomm.view.server import MAX_CHUNK_AGENT_FRAMES

    a = http(server, "POST", "/api/run",
             json.dumps({"N": 2000, "steps": 101, "stride": 1}).encode())
    assert a.status == 200 and a.json()["frames"] == 102
    run, most = a.json()["run"], MAX_CHUNK_AGENT_FRAMES // 2000
    a = http(server, "GET", f"/api/links?run={run}&model=visual&start=0&stop={most + 1}")
    assert a.status == 400 and f"at most {most} frames" in a.json()["error"]
    a = http(server, "GET", f"/api/links?run={run}&model=metric&start=0&stop={most}")
    assert a.status == 200 and a.json()["stop"] == most


def test_defaults_and_sliders_stay_valid():
    """Every task's defaults and the N slider's top at them are within the bounds (the
    command line and the page never ask for more)."""
    from swarmcomm.tasks.base import names

    for task in names():
        req = run_request({"task": task})
        run_request({"task": task, "N": SLIDERS["N"][1]})
        assert req.cfg.swarm.N * req.cfg.steps <= MAX_AGENT_STEPS


def test_recorded_links_are_bounded():
    from swarmcomm.view.record import record_trial

    req = run_request({"N": 50, "steps": 10, "d_met": 1e6})  # every agent sees every other
    with pytest.raises(ConfigError, match="links exceed") as err:
        record_trial(req.cfg, 0, max_links=50 * 49 * 3)
    assert err.value.field == "stride"
    assert record_trial(req.cfg, 0, max_links=50 * 49 * 11).n_frames == 11


# ------------------------------------------------------------------ a client that goes away
def test_client_disconnect_stops_its_run(server):
    before = dict(server.runner.counts)
    # about half a minute of work: N * steps = MAX_AGENT_STEPS
    body = json.dumps({"N": 2000, "steps": MAX_AGENT_STEPS // 2000}).encode()
    sock = socket.create_connection(("127.0.0.1", server.port), timeout=10)
    try:
        sock.sendall(_post_head(server, f"Content-Length: {len(body)}\r\n") + body)
        deadline = time.monotonic() + 60
        while not (s := status(server))["running"] or s["t"] < 1:
            assert time.monotonic() < deadline, "the run did not start"
            time.sleep(0.05)
    finally:
        sock.close()  # the client goes away mid-run
    gone = time.monotonic()
    while status(server)["running"]:
        assert time.monotonic() - gone < 3, "the run went on after its client left"
        time.sleep(0.05)
    s = status(server)
    assert s["t"] < s["steps"] and s["counts"]["disconnected"] == before["disconnected"] + 1
    assert s["counts"]["finished"] == before["finished"]
    assert s["counts"]["superseded"] == before["superseded"]
    a = http(server, "POST", "/api/run", SMALL)  # and the server runs the next one
    assert a.status == 200 and a.json()["N"] == 20


def test_cli_hands_its_names_to_the_guard(monkeypatch, capsys):
    pytest.importorskip("starlette", reason="the viewer needs starlette (pip install .[view])")
    pytest.importorskip("uvicorn", reason="the viewer needs uvicorn (pip install .[view])")
    import swarmcomm.view.server as server_module
    from swarmcomm.cli import main

    served = {}

    def fake_serve(app, sock, started=None):  # no server: the app and the socket are enough
        served["app"] = app
        sock.close()

    monkeypatch.setattr(server_module, "serve", fake_serve)
    assert main(["view", "--N", "10", "--steps", "5", "--port", "0", "--host", "127.0.0.1",
                 "--allow-host", "lab.example.org", "--allow-host", "LAB2.example.org"]) == 0
    (guard,) = [m for m in served["app"].user_middleware if m.cls is Guard]
    names = Guard(None, token="t", **{k: v for k, v in guard.kwargs.items()
                                      if k == "hosts"}).names
    assert {"127.0.0.1", "localhost", "::1", "lab.example.org", "lab2.example.org"} <= names
    assert "evil.example.com" not in names
