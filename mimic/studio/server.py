"""The studio's HTTP server: the standard library's ``ThreadingHTTPServer`` on the loopback address.

Why the standard library: the studio serves one user's page, a few static files and a
JSON API of ten calls; ``http.server`` does that with no dependency to install, audit or
keep up to date in a classroom without internet, and its threads let the page check a deck
while a run goes on. Its known weaknesses (no TLS, a simple request parser) do not matter
on loopback, and the checks below are ours, in one place (:meth:`Handler.refusal`):

* it listens on ``127.0.0.1`` only;
* the ``Host`` header must be this server's own address (``127.0.0.1:PORT`` or
  ``localhost:PORT``): a page on another site that re-points its name at 127.0.0.1 (DNS
  rebinding) is refused;
* an ``Origin`` (or ``Sec-Fetch-Site: cross-site``) from anywhere else is refused: another
  site's page cannot post to the API, even blindly;
* every API call carries the studio's token (random, made at start, in the address the
  command prints and opens): another user of a shared machine, who can reach its loopback
  port too, cannot use the studio without it;
* a POST must be ``application/json`` of a declared length under the limit;
* errors are JSON (or one line of text), never a traceback; the traceback of an
  unexpected fault goes to the terminal that started the studio.
"""

from __future__ import annotations

import json
import mimetypes
import secrets
import sys
import traceback
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from urllib.parse import urlsplit

from mimic.studio.api import ApiError, Studio

HOST = "127.0.0.1"
#: API calls by path: (HTTP method, Studio method, response kind).
ENDPOINTS = {
    "/api/info": ("GET", "info", "json"),
    "/api/check": ("POST", "check", "json"),
    "/api/run": ("POST", "run", "json"),
    "/api/code": ("POST", "code", "json"),
    "/api/translate": ("POST", "translate", "json"),
    "/api/open": ("POST", "open", "json"),
    "/api/save": ("POST", "save", "json"),
    "/api/values": ("POST", "values", "json"),
    "/api/listing": ("POST", "listing", "json"),
    "/api/csv": ("POST", "csv", "csv"),
}
STATIC_FILES = ("index.html", "studio.css", "editor.js", "plot.js", "studio.js", "LICENSE.txt")
#: The largest request body (bytes): a deck at its limit, JSON-escaped, and the request's fields.
BODY_SLACK = 64 * 1024
SOCKET_TIMEOUT_S = 30  # a client that sends nothing for this long is dropped
SECURITY_HEADERS = {
    "Content-Security-Policy": "default-src 'self'; img-src 'self' data: blob:; style-src 'self'; style-src-attr 'unsafe-inline'; script-src 'self'; "
                               "connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'",
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
    "Cross-Origin-Resource-Policy": "same-origin",
}


class StudioServer(ThreadingHTTPServer):
    """A ThreadingHTTPServer holding the :class:`Studio` and the token; ``url`` is the page's address."""

    daemon_threads = True
    allow_reuse_address = False  # two studios must not share a port

    def __init__(self, studio: Studio, port: int = 0, token: str | None = None, log=None):
        self.studio = studio
        self.token = token or secrets.token_urlsafe(18)
        self.log = log if log is not None else sys.stderr
        super().__init__((HOST, port), Handler)
        self.port = self.server_address[1]
        self.hosts = {f"127.0.0.1:{self.port}", f"localhost:{self.port}"}
        self.origins = {f"http://{h}" for h in self.hosts}

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.port}/?token={self.token}"


def _static(name: str) -> bytes:
    return resources.files("mimic.studio").joinpath("static", name).read_bytes()


class Handler(BaseHTTPRequestHandler):
    server: StudioServer
    server_version = "mimic-studio"
    sys_version = ""
    protocol_version = "HTTP/1.1"
    timeout = SOCKET_TIMEOUT_S

    # ------------------------------------------------------------------ logging and errors
    def log_message(self, format: str, *args) -> None:  # noqa: A002 (the base class's name)
        pass  # one line per request would drown the terminal; refusals are logged below

    def log_refusal(self, status: int, reason: str) -> None:
        print(f"mimic studio: refused {self.command} {urlsplit(self.path).path}: {reason}", file=self.server.log, flush=True)

    def send_error(self, code: int, message: str | None = None, explain: str | None = None) -> None:
        """The base class's errors (a malformed request line, an unsupported method) as JSON."""
        try:
            phrase = HTTPStatus(code).phrase
        except ValueError:
            phrase = "error"
        self.close_connection = True
        self._reply(code, {"error": message or phrase})

    # ------------------------------------------------------------------ replies
    def _reply(self, status: int, body, kind: str = "json", filename: str | None = None) -> None:
        if kind == "json":
            data = json.dumps(body, allow_nan=False).encode("utf-8")
            ctype = "application/json; charset=utf-8"
        elif kind == "csv":
            data = body.encode("utf-8")
            ctype = "text/csv; charset=utf-8"
        else:
            data, ctype = body, kind
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(data)))
        self.send_header("Cache-Control", "no-store")
        for key, value in SECURITY_HEADERS.items():
            self.send_header(key, value)
        if filename:
            self.send_header("Content-Disposition", f'attachment; filename="{filename}"')
        if self.close_connection:
            self.send_header("Connection", "close")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(data)

    def _refuse(self, status: int, reason: str) -> None:
        self.log_refusal(status, reason)
        self.close_connection = True
        self._reply(status, {"error": reason})

    # ------------------------------------------------------------------ the checks
    def refusal(self, api: bool) -> tuple[int, str] | None:
        """(status, reason) when the request is not from this studio's own page, else None."""
        server = self.server
        host = (self.headers.get("Host") or "").strip().lower()
        if host not in server.hosts:
            return 403, (f"Host {host or '(none)'} is not this studio's address ({HOST}:{server.port}); "
                         "open the address that 'mimic studio' printed")
        origin = self.headers.get("Origin")
        if origin is not None and origin.strip().lower() not in server.origins:
            return 403, f"a request from another site (Origin {origin}) is refused"
        if (self.headers.get("Sec-Fetch-Site") or "").lower() == "cross-site":
            return 403, "a request from another site (Sec-Fetch-Site: cross-site) is refused"
        if api:
            token = self.headers.get("X-Mimic-Token") or ""
            if not secrets.compare_digest(token.encode("utf-8", "replace"), server.token.encode("utf-8")):
                return 401, "the studio's token is missing or wrong; open the address that 'mimic studio' printed"
        return None

    def _body(self) -> dict:
        ctype = (self.headers.get("Content-Type") or "").split(";")[0].strip().lower()
        if ctype != "application/json":
            raise ApiError(415, f"the API takes application/json, not {ctype or 'a body without a Content-Type'}")
        length = self.headers.get("Content-Length")
        if length is None or not length.strip().isdigit():
            raise ApiError(411, "a request body needs its Content-Length")
        size = int(length)
        largest = self.server.studio.limits.deck_bytes * 2 + BODY_SLACK
        if size > largest:
            self.close_connection = True  # the body is not read
            raise ApiError(413, f"the request is {size:,} bytes, over the studio's limit of {largest:,}")
        raw = self.rfile.read(size)
        try:
            body = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ApiError(400, f"the request body is not JSON: {exc}") from None
        if not isinstance(body, dict):
            raise ApiError(400, "the request body must be a JSON object")
        return body

    # ------------------------------------------------------------------ methods
    def do_GET(self) -> None:
        self._handle("GET")

    def do_HEAD(self) -> None:
        self._handle("GET")

    def do_POST(self) -> None:
        self._handle("POST")

    def do_PUT(self) -> None:
        self._handle("PUT")

    def do_DELETE(self) -> None:
        self._handle("DELETE")

    def do_OPTIONS(self) -> None:
        # No CORS: a preflight from another site gets no Access-Control headers, so the
        # browser never sends its request.
        self._refuse(403, "cross-origin requests are not served")

    def _handle(self, method: str) -> None:
        try:
            path = urlsplit(self.path).path
            api = path.startswith("/api/")
            refused = self.refusal(api)
            if refused:
                self._refuse(*refused)
                return
            if api:
                self._api(method, path)
            else:
                self._file(method, path)
        except ApiError as exc:
            self._reply(exc.status, exc.to_dict())
        except (BrokenPipeError, ConnectionResetError):
            self.close_connection = True
        except Exception as exc:  # a fault of ours: one line for the page, the traceback for the terminal
            traceback.print_exc(file=self.server.log)
            self.close_connection = True
            try:
                self._reply(500, {"error": f"the studio failed on this request ({type(exc).__name__}: {exc}); "
                                           "the terminal that started it shows where"})
            except OSError:
                pass

    def _api(self, method: str, path: str) -> None:
        endpoint = ENDPOINTS.get(path)
        if endpoint is None:
            raise ApiError(404, f"no API call {path}; the calls: {', '.join(sorted(ENDPOINTS))}")
        wanted, name, kind = endpoint
        if method != wanted:
            raise ApiError(405, f"{path} takes {wanted}, not {method}")
        request = self._body() if method == "POST" else {}
        result = getattr(self.server.studio, name)(request)
        filename = None
        if kind == "csv":
            stem = str(request.get("name") or "deck").rsplit("/", 1)[-1].rsplit(".", 1)[0]
            filename = f"{stem or 'deck'}.csv"
        self._reply(200, result, kind, filename)

    def _file(self, method: str, path: str) -> None:
        if method != "GET":
            raise ApiError(405, f"{path} takes GET, not {method}")
        name = "index.html" if path in ("/", "/index.html") else path.removeprefix("/static/")
        if name not in STATIC_FILES:
            raise ApiError(404, f"no page {path}")
        ctype = mimetypes.guess_type(name)[0] or "application/octet-stream"
        if ctype.startswith("text/") or ctype.endswith("javascript"):
            ctype += "; charset=utf-8"
        self._reply(200, _static(name), ctype)


def warm_up(studio: Studio) -> None:
    """Parse, sort and run a small deck once, so that the page's first check and first run
    do not pay for building the grammar and the engine's first call."""
    text = "/WARM UP\n         Y        INT(-Y,1.)\n                  FIN(T,1.)\n                  END\n"
    try:
        studio.check({"text": text, "name": "warmup.deck"})
        studio.run({"text": text, "name": "warmup.deck"})
    except ApiError:
        pass
