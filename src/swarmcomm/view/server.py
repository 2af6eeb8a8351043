"""The viewer's local web server: a Starlette app served by uvicorn.

Routes:

- ``GET /``: the page (:mod:`swarmcomm.view.page`), with the command line's parameters as the
  sliders' starting values and the session's token.
- ``POST /api/run`` with a JSON object: run a trial with those parameters
  (:func:`swarmcomm.view.params.run_request`; a bad one is answered 400 with a message naming
  the field) and answer its frames (:func:`swarmcomm.view.data.trial_json`, without links).
  Runs never pile up: one runs at a time, on one worker thread, and each request supersedes
  every earlier one, which stops after its current iteration (or before it starts) and is
  answered 409; a run whose client disconnects stops the same way. The last two runs are kept
  for their links.
- ``GET /api/links?run=ID&model=M&start=A&stop=B``: N_i of frames A to B of a run under model
  M (:func:`swarmcomm.view.data.links_json`): the trial's own graph, or another model applied
  to the same states, on a second worker thread; at most :data:`MAX_CHUNK` frames and
  :data:`MAX_CHUNK_AGENT_FRAMES` agent-frames a request.
- ``GET /api/status``: whether a run is going, its iteration, and counters.

Every request first passes :class:`swarmcomm.view.guard.Guard`: the HTTP version, ``Host``
(this server's own names and port only), ``Origin`` (this server's, when sent), the session's
token under ``/api/`` (``X-Swarmcomm-Token``, written into the page), a JSON content type for a
POST, and the body's size; :func:`~swarmcomm.view.guard.read_body` bounds the time a body may
take and its nesting is bounded before it is parsed. The work a run may ask for is bounded by
:func:`~swarmcomm.view.params.run_request` and :data:`MAX_LINKS`.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import secrets
import socket
import threading
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from starlette.applications import Starlette
from starlette.middleware import Middleware
from starlette.requests import ClientDisconnect, Request
from starlette.responses import HTMLResponse, JSONResponse, Response
from starlette.routing import Route

from swarmcomm.errors import ConfigError
from swarmcomm.view.data import links_json, trial_json
from swarmcomm.view.guard import (
    BODY_TIMEOUT,
    MAX_BODY,
    BodyError,
    Guard,
    json_depth_ok,
    read_body,
)
from swarmcomm.view.page import page_html, server_boot
from swarmcomm.view.params import RunRequest, run_request
from swarmcomm.view.record import Recording, Superseded, record_trial

__all__ = ["Runner", "create_app", "serve", "bind", "make_server", "MAX_CHUNK",
           "MAX_CHUNK_AGENT_FRAMES", "MAX_LINKS", "MAX_CONNECTIONS"]

#: Frames of links one request may ask for (the page asks for 16 at a time) ...
MAX_CHUNK = 200
#: ... and agent-frames (N * frames): another model's graphs are computed for each.
MAX_CHUNK_AGENT_FRAMES = 200_000
#: Links N_i(t) a run may keep over its frames (int32: 200 MB); a denser trial is refused.
MAX_LINKS = 50_000_000
#: Connections served at once; more are answered 503 (the page needs a few).
MAX_CONNECTIONS = 32
#: Link chunks kept computed (per run and model).
_CACHE = 64


class Runner:
    """Runs trials one at a time; a newer request supersedes the others.

    Parameters
    ----------
    keep
        Finished runs kept (for their links), newest first.
    """

    def __init__(self, keep: int = 2) -> None:
        self._lock = threading.Lock()
        self._gen = 0
        self._keep = keep
        self._runs: OrderedDict[str, Recording] = OrderedDict()
        self._cache: OrderedDict[tuple, bytes] = OrderedDict()
        self.runs_pool = ThreadPoolExecutor(1, thread_name_prefix="swarmcomm-view-run")
        self.links_pool = ThreadPoolExecutor(1, thread_name_prefix="swarmcomm-view-links")
        self.progress = {"running": False, "t": 0, "steps": 0}
        #: superseded: stopped by a newer request; disconnected: stopped because its client
        #: went away.
        self.counts = {"requested": 0, "finished": 0, "superseded": 0, "disconnected": 0}

    def ticket(self) -> int:
        """A new request's number: every earlier request is superseded from now on."""
        with self._lock:
            self._gen += 1
            self.counts["requested"] += 1
            return self._gen

    def _stale(self, gen: int) -> bool:
        return gen != self._gen

    def run(self, gen: int, req: RunRequest, gone: threading.Event | None = None) -> bytes:
        """Run request ``gen`` (on the run thread) and answer its JSON.

        Raises
        ------
        Superseded
            A newer request came first or came while it ran, or ``gone`` was set (its client
            disconnected) before or while it ran.
        ConfigError
            Its links exceed :data:`MAX_LINKS`.
        """
        def stop() -> bool:
            return self._stale(gen) or (gone is not None and gone.is_set())

        def count() -> None:
            self.counts["superseded" if self._stale(gen) else "disconnected"] += 1

        if stop():
            count()
            raise Superseded
        self.progress.update(running=True, t=0, steps=req.cfg.steps)
        try:
            rec = record_trial(req.cfg, req.seed, stride=req.stride, cancel=stop,
                               progress=lambda t: self.progress.__setitem__("t", t),
                               max_links=MAX_LINKS)
        except Superseded:
            count()
            raise
        finally:
            self.progress["running"] = False
        rid = str(gen)
        body = json.dumps(trial_json(rec, run=rid), separators=(",", ":")).encode()
        with self._lock:
            self._runs[rid] = rec
            while len(self._runs) > self._keep:
                old, _ = self._runs.popitem(last=False)
                for key in [k for k in self._cache if k[0] == old]:
                    del self._cache[key]
            self.counts["finished"] += 1
        return body

    def recording(self, rid: str) -> Recording | None:
        with self._lock:
            return self._runs.get(rid)

    def links(self, rid: str, model: str, start: int, stop: int) -> bytes:
        """The JSON of :func:`swarmcomm.view.data.links_json` (on the links thread)."""
        key = (rid, model, start, stop)
        with self._lock:
            if key in self._cache:
                self._cache.move_to_end(key)
                return self._cache[key]
        rec = self.recording(rid)
        if rec is None:
            raise KeyError(rid)
        body = json.dumps(links_json(rec, model, start, stop), separators=(",", ":")).encode()
        with self._lock:
            if rid in self._runs:
                self._cache[key] = body
                while len(self._cache) > _CACHE:
                    self._cache.popitem(last=False)
        return body

    def close(self) -> None:
        """Supersede whatever runs and stop the worker threads."""
        self.ticket()
        self.runs_pool.shutdown(wait=True, cancel_futures=True)
        self.links_pool.shutdown(wait=True, cancel_futures=True)


def _error(err: ConfigError, status: int = 400) -> JSONResponse:
    return JSONResponse({"error": str(err), "field": err.field}, status_code=status)


def _int_param(query: Mapping[str, str], name: str) -> int:
    text = query.get(name)
    try:
        return int(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"invalid value for '{name}': an integer is required (got "
                          f"{text!r})", field=name) from None


def _refused(status: int, message: str, **headers: str) -> JSONResponse:
    return JSONResponse({"error": message, "field": None}, status_code=status, headers=headers)


async def _disconnected(request: Request) -> None:
    """Return when the client disconnects (the body was read: the server's next message is
    ``http.disconnect``, which uvicorn sends when the connection closes)."""
    while (await request.receive())["type"] != "http.disconnect":
        pass


def create_app(defaults: Mapping[str, Any] | None = None, *, runner: Runner | None = None,
               hosts: Iterable[str] = (), token: str | None = None, max_body: int = MAX_BODY,
               body_timeout: float = BODY_TIMEOUT) -> Starlette:
    """The viewer's app.

    Parameters
    ----------
    defaults
        The run's parameters by flat name (``task``, ``model``, ``seed``, ``N``, ``steps`` ...):
        the page's starting values, and the base that every request overrides. Validated here
        (:class:`ConfigError`).
    runner
        The :class:`Runner` (a new one by default); ``app.state.runner``.
    hosts
        Names the server answers to besides 127.0.0.1, localhost, [::1] and the address each
        connection came in on (:class:`~swarmcomm.view.guard.Guard`): the ``--host`` given,
        names allowed beside.
    token
        The session's token (a new random one by default); ``app.state.token``. The page
        sends it in the ``X-Swarmcomm-Token`` header of every ``/api/`` request.
    max_body, body_timeout
        Largest request body, bytes, and the seconds it may take to arrive (413, 408).
    """
    base = dict(defaults or {})
    first = run_request({}, base=base)  # bad command-line values fail before serving
    runner = runner or Runner()
    token = token or secrets.token_urlsafe(32)
    page = page_html(server_boot(first, token=token))

    async def index(request: Request) -> HTMLResponse:
        return HTMLResponse(page)

    async def run(request: Request) -> Response:
        try:
            raw = await read_body(request, limit=max_body, timeout=body_timeout)
        except BodyError as err:
            # the rest of the body is not read: close the connection rather than wait for it
            return _refused(err.status, str(err), connection="close")
        except ClientDisconnect:
            return _refused(400, "the client went away")
        if not json_depth_ok(raw):
            return _refused(400, "the body must be a JSON object of parameters (it nests too "
                            "deeply)")
        try:
            params = json.loads(raw)
        except (ValueError, UnicodeDecodeError, RecursionError):
            return _refused(400, "the body must be a JSON object")
        if not isinstance(params, dict):
            return _refused(400, "the body must be a JSON object of parameters")
        try:
            req = run_request(params, base=base)
        except ConfigError as err:
            return _error(err)
        gen = runner.ticket()
        gone = threading.Event()
        future = asyncio.get_running_loop().run_in_executor(runner.runs_pool, runner.run, gen,
                                                            req, gone)
        watch = asyncio.ensure_future(_disconnected(request))
        try:
            await asyncio.wait({future, watch}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            watch.cancel()
            if not future.done():
                gone.set()  # the client went away: its run stops after this iteration
        try:
            body = await future
        except Superseded:
            if gone.is_set():
                return _refused(409, "the client went away")
            return _refused(409, "superseded by a newer run")
        except ConfigError as err:
            return _error(err)
        return Response(body, media_type="application/json")

    async def links(request: Request) -> Response:
        q = request.query_params
        try:
            rid = q.get("run", "")
            rec = runner.recording(rid)
            if rec is None:
                return JSONResponse({"error": f"unknown run {rid!r} (a newer run replaced it)",
                                     "field": "run"}, status_code=404)
            from swarmcomm.comm.base import get_model

            model = q.get("model", rec.cfg.comm.model)
            get_model(model)
            start, stop = _int_param(q, "start"), _int_param(q, "stop")
            most = max(1, min(MAX_CHUNK, MAX_CHUNK_AGENT_FRAMES // rec.n))
            if not 0 <= start < stop <= rec.n_frames or stop - start > most:
                raise ConfigError(f"invalid frame range {start}:{stop}: it must lie within "
                                  f"0:{rec.n_frames}, at most {most} frames (of {rec.n} "
                                  "agents)", field="start")
        except ConfigError as err:
            return _error(err)
        loop = asyncio.get_running_loop()
        try:
            body = await loop.run_in_executor(runner.links_pool, runner.links, rid, model,
                                              start, stop)
        except KeyError:
            return JSONResponse({"error": f"unknown run {rid!r} (a newer run replaced it)",
                                 "field": "run"}, status_code=404)
        return Response(body, media_type="application/json")

    async def status(request: Request) -> JSONResponse:
        return JSONResponse({**runner.progress, "counts": dict(runner.counts)})

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette):
        yield
        runner.close()

    # a GET never starts a run: /api/run is POST only
    app = Starlette(routes=[Route("/", index), Route("/api/run", run, methods=["POST"]),
                            Route("/api/links", links), Route("/api/status", status)],
                    middleware=[Middleware(Guard, token=token, hosts=hosts, max_body=max_body)],
                    lifespan=lifespan)
    app.state.runner = runner
    app.state.token = token
    return app


def bind(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host:port`` (0: a free port); :class:`ConfigError` when the
    address cannot be used."""
    try:
        info = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
        sock = socket.socket(info[0], socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(info[4])
    except OSError as err:
        raise ConfigError(f"cannot listen on {host}:{port}: {err.strerror or err}",
                          field="port") from None
    sock.listen(64)
    return sock


def make_server(app: Starlette) -> Any:
    """The ``uvicorn.Server`` of the viewer: at most :data:`MAX_CONNECTIONS` connections at
    once, idle connections closed after 5 s."""
    import uvicorn

    return uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on",
                                         limit_concurrency=MAX_CONNECTIONS,
                                         timeout_keep_alive=5))


def serve(app: Starlette, sock: socket.socket,
          started: Callable[[], None] | None = None) -> None:
    """Serve ``app`` on a bound socket (:func:`bind`) until interrupted."""
    server = make_server(app)
    if started is not None:
        started()
    server.run(sockets=[sock])
