"""What the viewer's server accepts: an ASGI middleware in front of the app, and the body reader.

The viewer listens on this machine only, but every web page the user opens can send requests
to 127.0.0.1, and a DNS-rebinding page can even read the answers. :class:`Guard` therefore
answers, before any route runs:

- 505 to an HTTP version other than 1.0, 1.1 and 2 (h11 parses ``HTTP/9.9`` and would
  otherwise answer it as 1.1);
- 400 without a ``Host`` header, 421 when ``Host`` is not one of the server's own names
  (127.0.0.1, localhost, [::1], the address given to listen on, the address the connection
  came in on, the names allowed beside) with the port it listens on: a rebinding page's
  ``Host`` is its own domain;
- 403 when an ``Origin`` header is present and is not the server's own origin
  (``http://`` + the ``Host`` asked for), so that no other page's script is served;
- 403 to a request under ``/api/`` without the session's token in the
  ``X-Swarmcomm-Token`` header: a random string made with the app and written into the page
  it serves, which only a page of this origin can read (a custom header also makes the
  browser ask, by a preflight this server never grants, before any cross-origin request);
- 415 to a ``POST`` under ``/api/`` whose content type is not ``application/json`` (the
  ``text/plain`` POST a form or ``fetch(..., {mode: "no-cors"})`` may send without a
  preflight);
- 413 when ``Content-Length`` exceeds the body limit, at once, without waiting for a body.

:func:`read_body` reads a body up to that limit and within a time limit (413, 408), and
:func:`json_depth_ok` refuses deeply nested JSON before :func:`json.loads` recurses into it.
Every refusal is a JSON object ``{"error": ..., "field": null}`` (``Connection: close`` when
the body was not read, so that an endless body does not hold the connection).
"""

from __future__ import annotations

import asyncio
import ipaddress
import json
import secrets
from collections.abc import Awaitable, Callable, Iterable, MutableMapping
from typing import Any

from starlette.requests import Request

__all__ = ["Guard", "BodyError", "read_body", "json_depth_ok", "TOKEN_HEADER", "MAX_BODY",
           "BODY_TIMEOUT", "MAX_DEPTH", "HTTP_VERSIONS", "LOOPBACK_NAMES", "host_name"]

#: The header that carries the session's token.
TOKEN_HEADER = "X-Swarmcomm-Token"
#: Largest request body, bytes (a run's parameters are a few hundred).
MAX_BODY = 64 * 1024
#: Seconds a request body may take to arrive, in all.
BODY_TIMEOUT = 10.0
#: Deepest JSON nesting a request body may have (parameters are one flat object).
MAX_DEPTH = 8
#: The HTTP versions served (as the ASGI scope names them).
HTTP_VERSIONS = frozenset({"1.0", "1.1", "2"})
#: The loopback names every server answers to.
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1")
#: Headers on every answer: never framed by another page, never sniffed, never cached (the
#: page carries the token), no referrer sent.
_HEADERS = [(b"x-frame-options", b"DENY"),
            (b"content-security-policy", b"frame-ancestors 'none'"),
            (b"x-content-type-options", b"nosniff"), (b"cache-control", b"no-store"),
            (b"referrer-policy", b"no-referrer")]

Scope = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[MutableMapping[str, Any]]]
Send = Callable[[MutableMapping[str, Any]], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]


def host_name(name: str) -> str:
    """A host name as compared: lower case, an IPv6 address without brackets, an IP address in
    its canonical form (``::0001`` is ``::1``)."""
    name = name.strip().lower()
    if name.startswith("[") and name.endswith("]"):
        name = name[1:-1]
    try:
        return str(ipaddress.ip_address(name))
    except ValueError:
        return name


def _split_host(value: str) -> tuple[str, int | None] | None:
    """``Host`` as (name, port or None); None when it is malformed."""
    value = value.strip()
    if value.startswith("["):  # [v6] or [v6]:port
        end = value.find("]")
        if end < 0:
            return None
        name, rest = value[1:end], value[end + 1:]
        if rest and not rest.startswith(":"):
            return None
        port_text = rest[1:] if rest else None
    elif value.count(":") == 1:
        name, port_text = value.split(":")
    elif ":" in value:
        return None  # a bare IPv6 address needs its brackets
    else:
        name, port_text = value, None
    if not name:
        return None
    if port_text is None:
        return host_name(name), None
    if not port_text.isdigit() or len(port_text) > 5:
        return None
    return host_name(name), int(port_text)


def _same_origin(origin: str, name: str, port: int | None) -> bool:
    """Whether ``Origin`` is http:// and the authority of ``Host`` (name, port); a page of
    another origin, a sandboxed frame or a file (``null``) is not."""
    scheme, sep, authority = origin.partition("://")
    if scheme.lower() != "http" or not sep or "/" in authority:
        return False
    theirs = _split_host(authority)
    return theirs is not None and theirs[0] == name and (theirs[1] or 80) == (port or 80)


def _refusal(status: int, message: str, *, close: bool = False) -> list[MutableMapping[str, Any]]:
    body = json.dumps({"error": message, "field": None}).encode()
    headers = [(b"content-type", b"application/json"),
               (b"content-length", str(len(body)).encode())]
    if close:
        headers.append((b"connection", b"close"))
    return [{"type": "http.response.start", "status": status, "headers": headers},
            {"type": "http.response.body", "body": body}]


class Guard:
    """The viewer's request checks, in front of its app (see the module's docstring).

    Parameters
    ----------
    app
        The ASGI app guarded.
    token
        The session's token (:func:`secrets.token_urlsafe`), required under ``/api/``.
    hosts
        Names the server answers to besides :data:`LOOPBACK_NAMES` and the address each
        connection came in on: the address given to listen on, and any name allowed beside
        (compared by :func:`host_name`).
    max_body
        Largest ``Content-Length`` accepted, bytes.
    """

    def __init__(self, app: ASGIApp, *, token: str, hosts: Iterable[str] = (),
                 max_body: int = MAX_BODY) -> None:
        self.app = app
        self.token = token
        self.names = frozenset(host_name(h) for h in (*LOOPBACK_NAMES, *hosts) if h)
        self.max_body = int(max_body)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        refusal = self.check(scope)
        if refusal is not None:
            # the body is not read: close the connection rather than wait for it
            for message in _refusal(*refusal, close=True):
                await send(message)
            return

        async def send_with_headers(message: MutableMapping[str, Any]) -> None:
            if message["type"] == "http.response.start":
                message = dict(message)
                message["headers"] = [*message.get("headers", ()), *_HEADERS]
            await send(message)

        await self.app(scope, receive, send_with_headers)

    def allowed(self, name: str, port: int | None, server: Any) -> bool:
        """Whether ``Host`` (name, port) names this server, which ``server`` is (the ASGI
        scope's (address, port) of the connection's local end, or None)."""
        local_name, local_port = (None, None) if not server else (host_name(str(server[0])),
                                                                  server[1])
        if name not in self.names and name != local_name:
            return False
        if local_port is None:
            return True
        return (80 if port is None else port) == int(local_port)

    def check(self, scope: Scope) -> tuple[int, str] | None:
        """The refusal of a request, (status, message), or None when it may go on."""
        version = str(scope.get("http_version", ""))
        if version not in HTTP_VERSIONS:
            return 505, f"HTTP version {version!r} is not supported (1.0, 1.1 or 2)"
        headers: dict[str, str] = {}
        for key, value in scope.get("headers", ()):
            # a repeated header of these is refused below, not merged
            k = key.decode("latin-1").lower()
            headers[k] = value.decode("latin-1") if k not in headers else "\0"
        host = headers.get("host")
        if host is None:
            return 400, "a Host header is required"
        parsed = _split_host(host)
        if parsed is None or not self.allowed(*parsed, scope.get("server")):
            return 421, (f"this server does not answer to Host {host[:100]!r} (it answers to "
                         "the address it listens on)")
        origin = headers.get("origin")
        if origin is not None and not _same_origin(origin, *parsed):
            return 403, f"cross-origin request from {origin[:100]!r} refused"
        path = str(scope.get("path", ""))
        if path.startswith("/api/"):
            if not secrets.compare_digest(headers.get(TOKEN_HEADER.lower(), "").encode(),
                                          self.token.encode()):
                return 403, (f"the {TOKEN_HEADER} header is missing or wrong (the page served "
                             "at / sends it)")
            if scope.get("method") == "POST":
                kind = headers.get("content-type", "").split(";")[0].strip().lower()
                if kind != "application/json":
                    return 415, "the body must be JSON (Content-Type: application/json)"
        length = headers.get("content-length")
        if length is not None:
            if not length.isdigit():
                return 400, "invalid Content-Length"
            if int(length) > self.max_body:
                return 413, f"the request body is larger than {self.max_body} bytes"
        return None


class BodyError(Exception):
    """A request body refused while read: its HTTP status and message."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


async def read_body(request: Request, *, limit: int = MAX_BODY,
                    timeout: float = BODY_TIMEOUT) -> bytes:
    """A request's body, read as it arrives.

    Parameters
    ----------
    request
        The request (its ``Content-Length``, if any, was checked by :class:`Guard`; a chunked
        body is counted here).
    limit
        Largest body, bytes.
    timeout
        Seconds the whole body may take.

    Returns
    -------
    bytes

    Raises
    ------
    BodyError
        413 when the body grows past ``limit``, 408 when it takes longer than ``timeout``.
    ClientDisconnect
        The client went away.
    """
    chunks: list[bytes] = []
    size = 0
    try:
        async with asyncio.timeout(timeout):
            async for chunk in request.stream():
                size += len(chunk)
                if size > limit:
                    raise BodyError(413, f"the request body is larger than {limit} bytes")
                chunks.append(chunk)
    except TimeoutError:
        raise BodyError(408, f"the request body did not arrive within {timeout:g} s") from None
    return b"".join(chunks)


def json_depth_ok(body: bytes, max_depth: int = MAX_DEPTH) -> bool:
    """Whether the arrays and objects of a JSON text nest at most ``max_depth`` deep (brackets
    inside strings do not count); :func:`json.loads` recurses once per level, and 100,000
    levels exhaust its stack."""
    if body.count(b"[") + body.count(b"{") <= max_depth:
        return True  # the common case: too few brackets to nest deeper
    depth = 0
    in_string = escaped = False
    for byte in body:
        if in_string:
            if escaped:
                escaped = False
            elif byte == 0x5C:  # backslash
                escaped = True
            elif byte == 0x22:  # quote
                in_string = False
        elif byte == 0x22:
            in_string = True
        elif byte in (0x5B, 0x7B):  # [ {
            depth += 1
            if depth > max_depth:
                return False
        elif byte in (0x5D, 0x7D):  # ] }
            depth -= 1
    return True

