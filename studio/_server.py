"""The HTTP side: a standard-library ThreadingHTTPServer and one request handler.

No request path is ever joined to a directory: the page's three static files
are read from the package once, at start-up, and served from memory; uploads
are decoded from memory and kept there.

Endpoints (all answers ``Cache-Control: no-store``)::

    GET  /  /app.js  /style.css          the page
    GET  /api/state                      defaults, parameters, inputs, views (JSON)
    GET  /api/thumb/<slot>               PNG thumbnail of an input
    POST /api/render   {id, client, params, view, size, format, level, base}   RGBA8 pixels (format raw)
                                         or a JPEG preview (format jpeg), whole or (with `base`) only the
                                         rectangle changed since picture `base` (X-Rect); 409 if superseded
    POST /api/probe    {params, col, row}                 the map's values at a pixel (JSON)
    POST /api/upload?slot=S&name=N       body: the file's bytes -> state (JSON)
    POST /api/clear?slot=foreground
    POST /api/export   {params, bits, kind: png|bundle}   the file, as an attachment
"""

import errno
import hmac
import json
import math
import secrets
import socket
import threading
import time
import traceback
from http import HTTPStatus
from http.cookies import CookieError, SimpleCookie
from http.server import BaseHTTPRequestHandler
from importlib import resources
from urllib.parse import parse_qs, urlsplit

from .. import render

from ._net import IO_TIMEOUT, PooledHTTPServer, buffered
from ._delta import Frames
from ._session import PREVIEW_LEVELS, SIZES, params_from_json
from ._views import VIEWS
from ._wire import FORMATS, display_codes, encode_codes

_STATIC = {"/": ("index.html", "text/html; charset=utf-8"),
           "/index.html": ("index.html", "text/html; charset=utf-8"),
           "/app.js": ("app.js", "text/javascript; charset=utf-8"),
           "/style.css": ("style.css", "text/css; charset=utf-8")}
_MAX_JSON = 1 << 20
#: Addresses that only this machine can reach; anything else needs the token.
LOOPBACK = ("127.0.0.1", "localhost", "::1")
#: Longest client token the server keeps state for (the page's are 11 characters).
MAX_CLIENT = 64


def load_static():
    """The page's files from the package data, as {request path: (bytes, content type)}."""
    folder = resources.files(__package__) / "static"
    return {path: ((folder / name).read_bytes(), ctype) for path, (name, ctype) in _STATIC.items()}


def _choice(req, key, choices, default):
    value = req.get(key, default)
    if not isinstance(value, str) or value not in choices:
        raise render.ShapemapError(f"`{key}` must be one of {', '.join(choices)}; got {_short(value)}")
    return value


def _number(req, key):
    """A request's optional number (an id), as float, or None."""
    value = req.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise render.ShapemapError(f"`{key}` must be a number; got {value!r:.40}")
    return float(value)


def _short(value):
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


class _Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"
    server_version = "shapestudio"
    timeout = IO_TIMEOUT

    def handle(self):
        """One request, and more only if the client already sent them; the server parks the rest."""
        self.close_connection = True
        self.handle_one_request()
        while not self.close_connection and buffered(self):
            self.handle_one_request()

    def log_error(self, format, *args):  # noqa: A002 - timeouts and bad request lines: only with -v
        if self.server.verbose:
            super().log_error(format, *args)

    # -- plumbing ----------------------------------------------------------------
    def log_message(self, format, *args):  # noqa: A002 - the base class's name
        if self.server.verbose:
            super().log_message(format, *args)

    def _send(self, status, body, ctype, headers=None):
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        for key, value in (headers or {}).items():
            self.send_header(key, value)
        for key, value in getattr(self, "_extra_headers", ()):
            self.send_header(key, value)
        self._extra_headers = []
        if self.close_connection:
            self.send_header("Connection", "close")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, obj, status=HTTPStatus.OK):
        self._send(status, json.dumps(obj).encode(), "application/json")

    def _error(self, message, status=HTTPStatus.BAD_REQUEST):
        self._json({"error": (str(message).splitlines() or [""])[0][:500]}, status)

    def _token_ok(self):
        """Off loopback: the request carries the server's token (query, cookie or X-Shapestudio-Token header)."""
        token = self.server.token
        if token is None:
            return True
        url = urlsplit(self.path)
        given = parse_qs(url.query).get("token", [None])[-1]
        if given is not None:
            if hmac.compare_digest(given.encode(), token.encode()):
                # the page's own requests then carry it as a cookie, as Jupyter's do
                self._extra_headers = [("Set-Cookie", f"{self.server.cookie}={token}; Path=/; HttpOnly; "
                                                      "SameSite=Strict")]
                return True
            return False
        given = self.headers.get("X-Shapestudio-Token")
        if given is None:
            try:
                morsel = SimpleCookie(self.headers.get("Cookie", "")).get(self.server.cookie)
            except CookieError:
                morsel = None
            given = morsel.value if morsel is not None else ""
        return hmac.compare_digest(given.encode(), token.encode())

    def _allowed(self):
        """Refuse requests without the token (off loopback), other sites' pages (Origin) and DNS-rebinding names (Host)."""
        if not self._token_ok():
            self.close_connection = True
            self._error("this studio needs its token: open the address shapestudio printed (it ends in ?token=...)",
                        HTTPStatus.FORBIDDEN)
            return False
        host = self.headers.get("Host", "")
        if self.server.allowed_hosts and host not in self.server.allowed_hosts:
            self._error(f"unexpected Host {host!r}", HTTPStatus.FORBIDDEN)
            return False
        origin = self.headers.get("Origin")
        if origin is not None and origin not in (f"http://{h}" for h in self.server.allowed_hosts or (host,)):
            self._error(f"requests from {origin!r} are not allowed", HTTPStatus.FORBIDDEN)
            return False
        return True

    def _body(self, limit):
        try:
            length = int(self.headers.get("Content-Length", ""))
        except ValueError:
            self.close_connection = True
            self._error("a Content-Length is required", HTTPStatus.LENGTH_REQUIRED)
            return None
        if length > limit:
            self.close_connection = True  # the body is not read: the connection cannot be reused
            self._error(f"the upload is {length / 2**20:.1f} MB; the limit is {limit / 2**20:.0f} MB",
                        HTTPStatus.REQUEST_ENTITY_TOO_LARGE)
            return None
        if length < 0:
            self.close_connection = True
            self._error("the Content-Length must not be negative")
            return None
        data = self.rfile.read(length) if length > 0 else b""
        if len(data) != length:  # the client stopped sending: refuse, never decode part of a file
            self.close_connection = True
            self._error(f"the body ended after {len(data)} of {length} bytes")
            return None
        return data

    def _json_body(self):
        data = self._body(_MAX_JSON)
        if data is None:
            return None
        try:
            obj = json.loads(data or b"{}")
        except RecursionError:
            self._error("the request body is nested too deeply")
            return None
        except (ValueError, UnicodeDecodeError):
            self._error("the request body is not JSON")
            return None
        if not isinstance(obj, dict):
            self._error("the request body must be a JSON object")
            return None
        return obj

    def _guard(self, work):
        try:
            work()
        except render.ShapemapError as exc:
            self._error(str(exc))
        except OSError:  # the client went away (broken pipe, reset, timeout): nothing to answer
            self.close_connection = True
        except RecursionError:
            self._error("the request is nested too deeply")
        except Exception as exc:  # a bug: say so on the page, keep the server up
            traceback.print_exc()
            self._error(f"internal error: {exc.__class__.__name__}: {exc}", HTTPStatus.INTERNAL_SERVER_ERROR)

    # -- routes ------------------------------------------------------------------
    def do_GET(self):
        if not self._allowed():
            return
        url = urlsplit(self.path)
        if url.path in self.server.static:
            body, ctype = self.server.static[url.path]
            self._send(HTTPStatus.OK, body, ctype)
        elif url.path == "/favicon.ico":
            self._send(HTTPStatus.NO_CONTENT, b"", "image/x-icon")
        elif url.path == "/api/state":
            self._guard(lambda: self._json(self.server.studio.state()))
        elif url.path.startswith("/api/thumb/"):
            try:
                png = self.server.studio.thumbnail(url.path.rsplit("/", 1)[-1])
            except KeyError:
                self._error("no such input", HTTPStatus.NOT_FOUND)
                return
            self._send(HTTPStatus.OK, png, "image/png")
        else:
            self._error("not found", HTTPStatus.NOT_FOUND)

    do_HEAD = do_GET

    def do_POST(self):
        if not self._allowed():
            return
        url = urlsplit(self.path)
        query = {k: v[-1] for k, v in parse_qs(url.query).items()}
        route = {"/api/render": self._render, "/api/probe": self._probe, "/api/upload": self._upload,
                 "/api/clear": self._clear, "/api/export": self._export}.get(url.path)
        if route is None:
            self._body(_MAX_JSON)
            self._error("not found", HTTPStatus.NOT_FOUND)
            return
        self._guard(lambda: route(query))

    def _render(self, query):
        req = self._json_body()
        if req is None:
            return
        params = params_from_json(req.get("params", {}))
        request_id, base = _number(req, "id"), _number(req, "base")
        fmt = _choice(req, "format", FORMATS, "raw")
        view, size = _choice(req, "view", tuple(VIEWS), "composite"), _choice(req, "size", SIZES, "full")
        level = req.get("level", 0)
        if level not in PREVIEW_LEVELS or isinstance(level, bool):
            raise render.ShapemapError(f"`level` must be one of {', '.join(map(str, PREVIEW_LEVELS))}; "
                                       f"got {_short(level)}")
        client = req.get("client", "")
        if not isinstance(client, str) or len(client) > MAX_CLIENT:
            raise render.ShapemapError(f"`client` must be a text of at most {MAX_CLIENT} characters")
        t0 = time.perf_counter()
        result = self.server.studio.render(params, view=view, size=size, level=level, client=client,
                                           request_id=request_id)
        if result is None:
            self._json({"superseded": True, "id": request_id}, HTTPStatus.CONFLICT)
            return
        image, value_range = result
        t1 = time.perf_counter()
        codes, rect = display_codes(image), None
        # a page that sends `base` (even null) takes parts of previews: only what changed since that picture
        if "base" in req and size == "preview" and request_id is not None:
            rect = self.server.frames.part(client, base, request_id, codes)
        x, y, rw, rh = rect or (0, 0) + codes.shape[1::-1]
        body, ctype = encode_codes(codes[y:y + rh, x:x + rw], fmt)
        t2 = time.perf_counter()
        h, w = image.shape[:2]
        headers = {"X-Request-Id": str(request_id), "X-Width": str(w), "X-Height": str(h),
                   "X-Size": size, "X-Format": fmt, "X-Level": str(level if size == "preview" else 0),
                   "X-Render-Ms": f"{(t1 - t0) * 1e3:.2f}", "X-Encode-Ms": f"{(t2 - t1) * 1e3:.2f}"}
        if rect is not None:
            headers["X-Rect"], headers["X-Base"] = f"{x},{y},{rw},{rh}", str(base)
        if value_range is not None:
            headers["X-Range"] = f"{value_range[0]!r},{value_range[1]!r}"
        self._send(HTTPStatus.OK, body, ctype, headers)

    def _probe(self, query):
        req = self._json_body()
        if req is None:
            return
        params = params_from_json(req.get("params", {}))
        col, row = req.get("col"), req.get("row")
        if not all(isinstance(v, int) and not isinstance(v, bool) and abs(v) < 1 << 31 for v in (col, row)):
            raise render.ShapemapError("`col` and `row` must be integers")
        self._json(self.server.studio.probe(params, col, row))

    def _upload(self, query):
        studio = self.server.studio
        data = self._body(studio.max_upload)
        if data is None:
            return
        name = query.get("name", "upload")[:200]
        note = studio.set_input(query.get("slot", ""), data, name)
        state = studio.state()
        state["note"] = note
        self._json(state)

    def _clear(self, query):
        self._body(_MAX_JSON)
        self.server.studio.clear(query.get("slot", ""))
        self._json(self.server.studio.state())

    def _export(self, query):
        req = self._json_body()
        if req is None:
            return
        studio = self.server.studio
        params = params_from_json(req.get("params", {}))
        bits = req.get("bits")
        if isinstance(bits, str) and bits.strip().isdigit():
            bits = int(bits)
        if bits in ("", None):
            bits = None
        elif isinstance(bits, bool) or bits not in (8, 16):
            raise render.ShapemapError(f"`bits` must be 8 or 16; got {_short(bits)}")
        if _choice(req, "kind", ("png", "bundle"), "png") == "bundle":
            body, ctype, name = studio.export_bundle(params, bits), "application/zip", "shapestudio-scene.zip"
        else:
            body, ctype, name = studio.export_png(params, bits), "image/png", "shapestudio.png"
        self._send(HTTPStatus.OK, body, ctype, {"Content-Disposition": f'attachment; filename="{name}"'})


class StudioServer(PooledHTTPServer):
    """The studio's HTTP server (see studio/_net.py) around a :class:`studio.Studio`.

    On a loopback address (127.0.0.1, localhost, ::1) only this machine's names
    are served. On any other address every request must carry a random token,
    which :attr:`url` holds (the page keeps it as a cookie), and :attr:`warning`
    says so.
    """

    def __init__(self, studio, host="127.0.0.1", port=0, *, verbose=False, token=None):
        if not isinstance(port, int) or isinstance(port, bool) or not 0 <= port <= 65535:
            raise render.ShapemapError(f"--port {port}: a port is 0 to 65535 (--port 0 picks a free one)")
        try:
            family = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0][0]
        except (socket.gaierror, UnicodeError):
            raise render.ShapemapError(f"--host {host}: not an address of this machine") from None
        try:
            super().__init__((host, port), _Handler, family=family)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise render.ShapemapError(f"--port {port}: the port is in use (another shapestudio?); "
                                           "--port 0 picks a free one") from None
            if exc.errno == errno.EACCES:
                raise render.ShapemapError(f"--port {port}: not allowed to listen there; "
                                           "--port 0 picks a free one") from None
            if exc.errno in (errno.EADDRNOTAVAIL, errno.EAFNOSUPPORT):
                raise render.ShapemapError(f"--host {host}: not an address of this machine") from None
            raise
        self.studio = studio
        self.frames = Frames()  # the last previews sent, to send only what changed (studio/_delta.py)
        self.verbose = verbose
        self.static = load_static()
        self.host = host
        port = self.server_address[1]
        self.cookie = f"shapestudio-token-{port}"
        self.allowed_hosts = None
        self.token = None
        self.warning = None
        if host in LOOPBACK:
            self.allowed_hosts = {f"127.0.0.1:{port}", f"localhost:{port}", f"[::1]:{port}"}
        else:
            self.token = token or secrets.token_urlsafe(24)
            self.warning = (f"shapestudio: warning: listening on {host}, which other machines may reach; "
                            "only requests with the token in the address below are served")

    @property
    def url(self):
        host, port = self.server_address[:2]
        host = {"0.0.0.0": "127.0.0.1", "": "127.0.0.1", "::": "::1"}.get(host, host)
        if ":" in host:
            host = f"[{host}]"
        return f"http://{host}:{port}/" + (f"?token={self.token}" if self.token else "")


def serve_in_thread(studio, host="127.0.0.1", port=0):
    """Start a :class:`StudioServer` in a daemon thread; returns the server (``.url``, ``.shutdown()``)."""
    server = StudioServer(studio, host, port)
    threading.Thread(target=server.serve_forever, daemon=True, name="shapestudio").start()
    return server
