"""The server answers only its own page: loopback, its Host, its Origin, its token, JSON in
and out, limits on the body, and never a traceback."""

import http.client
import json
import socket

import pytest

from mimic.studio.server import HOST


def request(server, method, path, body=None, headers=None, token=True, host=None, raw=None):
    """(status, headers, body as JSON or text) of one request with exactly these headers."""
    connection = http.client.HTTPConnection(HOST, server.port, timeout=30)
    connection.putrequest(method, path, skip_host=True, skip_accept_encoding=True)
    connection.putheader("Host", host or f"127.0.0.1:{server.port}")
    sent = dict(headers or {})
    if token:
        sent.setdefault("X-Mimic-Token", server.token)
    data = raw if raw is not None else (json.dumps(body).encode() if body is not None else None)
    if data is not None:
        sent.setdefault("Content-Type", "application/json")
        sent.setdefault("Content-Length", str(len(data)))
    for key, value in sent.items():
        connection.putheader(key, value)
    connection.endheaders(data)
    response = connection.getresponse()
    text = response.read().decode()
    connection.close()
    kind = response.getheader("Content-Type", "")
    return response.status, response, json.loads(text) if "json" in kind else text


def test_the_server_listens_on_the_loopback_address_only(server):
    assert server.server_address[0] == "127.0.0.1"


def test_the_page_and_its_scripts_are_served_from_the_package_with_a_strict_policy(server):
    status, response, text = request(server, "GET", "/", token=False)
    assert status == 200 and "<title>mimic studio</title>" in text
    policy = response.getheader("Content-Security-Policy")
    assert "default-src 'self'" in policy and "script-src 'self'" in policy and "http" not in policy
    for name in ("studio.js", "editor.js", "plot.js", "studio.css", "LICENSE.txt"):
        assert request(server, "GET", f"/static/{name}", token=False)[0] == 200
    assert "src=\"http" not in text and "href=\"http" not in text  # nothing from outside


def test_the_api_answers_its_own_page(server):
    status, _, body = request(server, "GET", "/api/info")
    assert status == 200 and body["initial"] == "polynomial.deck" and "polynomial.deck" in body["decks"]
    status, _, body = request(server, "POST", "/api/check", {"text": "/T\n         Y        INT(-Y,1.)\n                  FIN(T,1.)\n                  END\n"},
                              headers={"Origin": f"http://localhost:{server.port}"})
    assert status == 200 and body["ok"]


@pytest.mark.parametrize("host", ["evil.example:80", "127.0.0.1", "127.0.0.1:1", "localhost.evil.example"])
def test_a_foreign_host_is_refused_even_for_the_page(server, host):
    status, _, body = request(server, "GET", "/", host=host)
    assert status == 403 and "not this studio's address" in body["error"]


@pytest.mark.parametrize("origin", ["http://evil.example", "http://127.0.0.1:1", "null", "https://127.0.0.1"])
def test_a_foreign_origin_is_refused_and_the_refusal_logged(server, folder, origin):
    status, _, body = request(server, "POST", "/api/save", {"name": "planted.deck", "text": "/X\n"}, headers={"Origin": origin})
    assert status == 403 and "another site" in body["error"]
    assert not (folder / "planted.deck").exists()
    assert f"refused POST /api/save: a request from another site (Origin {origin})" in server.log.text


def test_a_cross_site_fetch_is_refused(server):
    status, _, body = request(server, "POST", "/api/check", {"text": ""}, headers={"Sec-Fetch-Site": "cross-site"})
    assert status == 403


def test_a_preflight_gets_no_cors_permission(server):
    status, response, _ = request(server, "OPTIONS", "/api/run", headers={"Origin": "http://evil.example"})
    assert status == 403 and response.getheader("Access-Control-Allow-Origin") is None


@pytest.mark.parametrize("token", [None, "", "wrong"])
def test_the_api_needs_the_studios_token(server, token):
    headers = {} if token is None else {"X-Mimic-Token": token}
    status, _, body = request(server, "GET", "/api/info", headers=headers, token=False)
    assert status == 401 and "token" in body["error"]


@pytest.mark.parametrize("path, status, words", [
    ("/api/nothing", 404, "no API call"),
    ("/../../etc/passwd", 404, "no page"),
    ("/static/../api.py", 404, "no page"),
])
def test_an_unknown_path_is_a_json_404(server, path, status, words):
    got, _, body = request(server, "GET", path)
    assert got == status and words in body["error"]


def test_a_call_by_the_wrong_method_is_a_405(server):
    status, _, body = request(server, "GET", "/api/run")
    assert status == 405 and "takes POST" in body["error"]


@pytest.mark.parametrize("raw, headers, status, words", [
    (b"{not json", {}, 400, "not JSON"),
    (b"[1, 2]", {}, 400, "JSON object"),
    (b"\xff\xfe", {}, 400, "not JSON"),
    (b"text=1", {"Content-Type": "application/x-www-form-urlencoded"}, 415, "application/json"),
    (b"{}", {"Content-Length": "abc"}, 411, "Content-Length"),
    (b"", {"Content-Length": str(10 ** 9)}, 413, "over the studio's limit"),
])
def test_a_malformed_request_gets_a_clear_error(server, raw, headers, status, words):
    got, _, body = request(server, "POST", "/api/check", raw=raw, headers=headers)
    assert got == status and words in body["error"]


def test_a_deck_error_on_run_comes_back_as_its_diagnostics(server):
    status, _, body = request(server, "POST", "/api/run", {"text": "/T\n         Y        INT(-Q,1.)\n                  FIN(T,1.)\n                  END\n"})
    assert status == 422 and any(d["message"].startswith("Q is used but never defined") for d in body["diagnostics"])


@pytest.mark.parametrize("line", [b"GARBAGE", b"GET / HTTP/7.0", b"BREW /coffee HTTP/1.1", b"GET /" + b"x" * 70000 + b" HTTP/1.1"])
def test_a_malformed_request_line_is_answered_in_json_not_a_traceback(server, line):
    with socket.create_connection((HOST, server.port), timeout=10) as s:
        s.sendall(line + b"\r\nHost: 127.0.0.1:%d\r\n\r\n" % server.port)
        reply = b""
        while chunk := s.recv(65536):
            reply += chunk
        reply = reply.decode()
    assert '{"error": ' in reply and "Traceback" not in reply and "<html" not in reply.lower()


def test_a_fault_inside_the_studio_is_one_line_for_the_page_and_a_traceback_for_the_terminal(server, monkeypatch):
    def broken(request):
        raise RuntimeError("a planted fault")

    monkeypatch.setattr(server.studio, "check", broken)
    status, _, body = request(server, "POST", "/api/check", {"text": ""})
    assert status == 500 and "RuntimeError: a planted fault" in body["error"] and "Traceback" not in json.dumps(body)
    assert "Traceback" in server.log.text


def test_the_page_saves_into_its_folder_and_opens_what_it_saved(server, folder):
    status, _, body = request(server, "POST", "/api/save", {"name": "lessons/mine.deck", "text": "/MINE\n"})
    assert status == 200 and "lessons/mine.deck" in body["decks"]
    assert (folder / "lessons" / "mine.deck").read_text() == "/MINE\n"
    status, _, body = request(server, "POST", "/api/open", {"name": "lessons/mine.deck"})
    assert status == 200 and body["text"] == "/MINE\n"
    status, _, body = request(server, "POST", "/api/save", {"name": "../escape.deck", "text": "/X\n"})
    assert status == 403 and not (folder.parent / "escape.deck").exists()


def test_the_csv_comes_as_a_download(server):
    deck = (folder_deck := server.studio.workspace.root / "polynomial.deck").read_text()
    _, _, run = request(server, "POST", "/api/run", {"text": deck, "name": "polynomial.deck", "overrides": {"KMC": 10000}})
    status, response, text = request(server, "POST", "/api/csv", {"run_id": run["run_id"], "name": "polynomial.deck"})
    assert status == 200 and response.getheader("Content-Disposition") == 'attachment; filename="polynomial.csv"'
    assert text.startswith("RUN,KMC,T,") and folder_deck.exists()
