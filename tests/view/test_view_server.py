"""The viewer's server: bad parameters get a 4xx and a message; rapid reruns supersede and
leak neither memory, threads nor processes."""

from __future__ import annotations

import json
import os
import threading
import urllib.error
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from swarmcomm.cli import main


def request(server, path: str, body=None, raw: bytes | None = None) -> tuple[int, dict]:
    """A request to the live server as its page sends it (the session's token; a POST of
    JSON)."""
    data = raw if raw is not None else None if body is None else json.dumps(body).encode()
    headers = {"X-Swarmcomm-Token": server.token}
    if data is not None:
        headers["Content-Type"] = "application/json"
    req = urllib.request.Request(server.url + path, data=data,
                                 method="POST" if data is not None else "GET", headers=headers)
    try:
        with urllib.request.urlopen(req, timeout=120) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as err:
        text = err.read()
        try:
            return err.code, json.loads(text)
        except ValueError:  # Starlette's own answers (405) are text
            return err.code, {"error": text.decode()}


@pytest.mark.parametrize("body,status,needle", [
    ({"N": "abc"}, 400, "'N'"),
    ({"N": True}, 400, "'N'"),
    ({"N": 0}, 400, "'N'"),
    ({"N": 10**6}, 400, "'N'"),
    ({"phi": 9}, 400, "'phi'"),
    ({"n_top": 2.5}, 400, "'n_top'"),
    ({"r_r": 30}, 400, "r_o must be greater than r_r"),
    ({"model": "nope"}, 400, "unknown communication model 'nope'"),
    ({"task": "nope"}, 400, "unknown task"),
    ({"warp": 9}, 400, "unknown parameter 'warp'"),
    ({"seed": -3}, 400, "'seed'"),
    ([1, 2], 400, "JSON object"),
])
def test_bad_parameters_get_400_and_a_message(live_server, body, status, needle):
    code, out = request(live_server, "api/run", body)
    assert code == status and needle in out["error"], out


def test_bad_requests_of_every_route(live_server):
    code, out = request(live_server, "api/run", raw=b"{not json")
    assert code == 400 and "JSON" in out["error"]
    code, out = request(live_server, "api/run", {"N": "abc"})
    assert code == 400 and "'N'" in out["error"]
    code, out = request(live_server, "api/run?N=20&steps=10")  # a GET never starts a run
    assert code == 405
    code, out = request(live_server, "api/links?run=nope&model=visual&start=0&stop=1")
    assert code == 404 and "unknown run" in out["error"]
    code, good = request(live_server, "api/run", {"N": 20, "steps": 10})
    assert code == 200 and good["N"] == 20 and good["frames"] == 11
    run = good["run"]
    for query, needle in [("model=nope&start=0&stop=1", "unknown communication model"),
                          ("model=metric&start=5&stop=2", "frame range"),
                          ("model=metric&start=0&stop=99", "frame range"),
                          ("model=metric&start=x&stop=2", "'start'")]:
        code, out = request(live_server, f"api/links?run={run}&{query}")
        assert code == 400 and needle in out["error"], (query, out)
    code, out = request(live_server, f"api/links?run={run}&model=metric&start=0&stop=11")
    assert code == 200 and out["model"] == "metric" and out["stop"] == 11


def _rss_kib() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError("no VmRSS")


def _children() -> int:
    me, n = str(os.getpid()), 0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            if stat.read_text().rsplit(")", 1)[1].split()[1] == me:
                n += 1
        except (OSError, IndexError):
            pass
    return n


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads /proc (Linux)")
def test_rapid_reruns_supersede_and_do_not_leak(live_server):
    counts = live_server.runner.counts

    def burst(ns):
        with ThreadPoolExecutor(8) as pool:
            return list(pool.map(lambda n: request(live_server, "api/run",
                                                   {"N": n, "steps": 60})[0], ns))

    burst(range(20, 36))  # warm up: kernels, caches, the worker threads
    rss, threads, tasks = _rss_kib(), threading.active_count(), len(os.listdir("/proc/self/task"))
    children = _children()
    before = dict(counts)
    codes = burst(range(20, 120))  # 100 slider changes, eight in flight at a time
    assert set(codes) <= {200, 409} and len(codes) == 100
    superseded = counts["superseded"] - before["superseded"]
    finished = counts["finished"] - before["finished"]
    assert superseded == codes.count(409) and finished == codes.count(200)
    assert superseded >= 20, counts  # runs were cut short or skipped, not queued
    # the server still answers the newest
    code, out = request(live_server, "api/run", {"N": 77, "steps": 30})
    assert code == 200 and out["N"] == 77
    assert len(live_server.runner._runs) <= 2
    assert _rss_kib() - rss < 300 * 1024  # KiB: generous; a leak of the recordings is more
    assert threading.active_count() <= threads + 1
    assert len(os.listdir("/proc/self/task")) <= tasks + 2
    assert _children() == children
    names = [t.name for t in threading.enumerate() if t.name.startswith("swarmcomm-view-run")]
    assert len(names) <= 1


def test_cli_refuses_bad_options(capsys, tmp_path):
    assert main(["view", "--N", "abc", "--out", str(tmp_path / "x.html")]) == 2
    assert "'N'" in capsys.readouterr().err
    assert main(["view", "--N", "20", "--out", str(tmp_path / "x.png")]) == 2
    assert ".html" in capsys.readouterr().err
    assert main(["view", "--port", "70000"]) == 2
    assert "--port" in capsys.readouterr().err


def test_cli_without_the_web_stack_says_what_to_install(monkeypatch, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "uvicorn", None)  # as if not installed
    assert main(["view", "--port", "0"]) == 2
    assert 'pip install "swarmcomm[view]"' in capsys.readouterr().err


def test_cli_writes_a_self_contained_file(tmp_path, capsys):
    out = tmp_path / "trial.html"
    assert main(["view", "goal", "--N", "20", "--steps", "15", "--seed", "2", "--out",
                 str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    html = out.read_text()
    assert '"mode":"file"' in html and "goal area" in html
    for ref in ("src=", "href=\"http", "@import", "url(http"):  # nothing to fetch
        assert ref not in html
