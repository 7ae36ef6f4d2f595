"""`dotcal ui` refuses what it should: a request without the token (when one is set)
gets 401, a cross-site POST or websocket and a request naming another host are refused
(and a real page of another origin cannot change the station), another address needs a
token, and bad preview settings are refused before anything starts. The page itself,
opened with its token, carries it on every request: it loads with no console error,
and a camera that is not there shows as disconnected."""

from __future__ import annotations

import http.client
import json
import socket
import threading
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from dotcal.cli import main
from dotcal.storage import open_store
from emu_util import TEST_SCENARIO
from station_browser import StationServer, browser_page, focus_with_keyboard, shot

TOKEN = "s3cret-token"
TARGET = TEST_SCENARIO["target"]


@pytest.fixture
def guarded(tmp_path: Path) -> Iterator[tuple[StationServer, Path]]:
    db = tmp_path / "station.db"
    server = StationServer(
        ["--port", str(tmp_path / "no-camera-here"), "--target", TARGET, "--token", TOKEN, "--db", str(db)]
        + ["--station", "line1-st3"]
    )
    try:
        yield server, db
    finally:
        assert server.stop() == 0, server.stderr


def ask(
    server: StationServer, method: str, path: str, headers: dict[str, str] | None = None, body: Any = None
) -> tuple[int, str]:
    host, port = server.base.removeprefix("http://").rsplit(":", 1)
    conn = http.client.HTTPConnection(host, int(port), timeout=30)
    data = None if body is None else json.dumps(body).encode()
    conn.request(method, path, body=data, headers=headers or {})
    answer = conn.getresponse()
    text = answer.read().decode(errors="replace")
    conn.close()
    return answer.status, text


def csrf_of(server: StationServer) -> str:
    status, page = ask(server, "GET", f"/?token={TOKEN}")
    assert status == 200
    start = page.index('name="dotcal-csrf" content="') + len('name="dotcal-csrf" content="')
    return page[start : page.index('"', start)]


def test_without_the_token_every_request_gets_401(guarded: tuple[StationServer, Path]) -> None:
    server, _ = guarded
    for method, path in (("GET", "/"), ("GET", "/static/station.js"), ("GET", "/api/history")):
        status, text = ask(server, method, path)
        assert status == 401 and "token" in text, (path, status, text)
        assert ask(server, method, path, {"X-Dotcal-Token": "wrong"})[0] == 401
    assert ask(server, "GET", "/static/station.js", {"X-Dotcal-Token": TOKEN})[0] == 200
    status, _ = ask(server, "POST", "/api/cameras/0/clear", {"Content-Type": "application/json"}, {})
    assert status == 401


def test_cross_site_and_foreign_host_requests_are_refused(guarded: tuple[StationServer, Path]) -> None:
    server, _ = guarded
    csrf = csrf_of(server)
    good = {"X-Dotcal-Token": TOKEN, "X-Dotcal-CSRF": csrf, "Content-Type": "application/json"}
    thresholds = {"thresholds": "rms<0.2"}
    assert ask(server, "POST", "/api/station", good, thresholds) == (
        200,
        json.dumps({"station": "line1-st3", "thresholds": "rms<0.2"}),
    )
    refused = [
        {k: v for k, v in good.items() if k != "X-Dotcal-CSRF"},
        good | {"X-Dotcal-CSRF": "guessed"},
        good | {"Origin": "http://evil.example"},
        good | {"Sec-Fetch-Site": "cross-site"},
        good | {"Host": "evil.example"},  # DNS rebinding: the browser names the attacker's host
    ]
    for headers in refused:
        status, text = ask(server, "POST", "/api/station", headers, {"thresholds": "rms<9"})
        assert status == 403, (headers, status, text)
    assert ask(server, "GET", "/", {"Host": f"evil.example:{server.base.rsplit(':', 1)[1]}"})[0] == 403
    plain = good | {"Content-Type": "text/plain"}  # what a cross-site form can send
    assert ask(server, "POST", "/api/station", plain, {"thresholds": "rms<9"})[0] == 415
    status, text = ask(server, "GET", "/api/station", {"X-Dotcal-Token": TOKEN})
    assert status == 200 and json.loads(text)["thresholds"] == "rms<0.2"
    status, text = ask(server, "POST", "/api/station", good, {"thresholds": "rms<<0.1"})
    assert status == 400 and "rms<<0.1" in text


def test_a_foreign_websocket_is_refused(guarded: tuple[StationServer, Path]) -> None:
    server, _ = guarded
    host, port = server.base.removeprefix("http://").rsplit(":", 1)
    for origin, expect in (("http://evil.example", b" 403 "), (server.base, b" 101 ")):
        with socket.create_connection((host, int(port)), timeout=30) as sock:
            sock.sendall(
                (
                    f"GET /ws?token={TOKEN} HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
                    "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                    f"Sec-WebSocket-Version: 13\r\nOrigin: {origin}\r\n\r\n"
                ).encode()
            )
            assert expect in sock.recv(200).split(b"\r\n")[0] + b" ", origin


class _EvilPage(BaseHTTPRequestHandler):
    """A page of another origin that tries to change the station's thresholds."""

    target = ""

    def do_GET(self) -> None:  # noqa: N802 (http.server's name)
        page = f"""<!DOCTYPE html><html><body>
<form id="f" action="{self.target}/api/station?token={TOKEN}" method="post" enctype="text/plain">
<input name='{{"thresholds": "rms<99", "x": "' value='"}}'></form>
<script>
fetch("{self.target}/api/station?token={TOKEN}", {{method: "POST", mode: "no-cors",
  headers: {{"Content-Type": "text/plain"}}, body: JSON.stringify({{thresholds: "rms<98"}})}})
  .finally(() => document.getElementById("f").submit());
</script></body></html>"""
        self.send_response(200)
        self.send_header("Content-Type", "text/html")
        self.end_headers()
        self.wfile.write(page.encode())

    def log_message(self, *args: Any) -> None:
        pass


def test_a_page_of_another_site_cannot_change_the_station(guarded: tuple[StationServer, Path]) -> None:
    server, _ = guarded
    _EvilPage.target = server.base
    evil = ThreadingHTTPServer(("127.0.0.2", 0), _EvilPage)
    threading.Thread(target=evil.serve_forever, daemon=True).start()
    try:
        with browser_page() as (page, _errors):
            # 127.0.0.2 is another origin (and another host) than the station's 127.0.0.1
            page.goto(f"http://127.0.0.2:{evil.server_address[1]}/")
            page.wait_for_url(f"{server.base}/api/station*")  # the form went: its answer is shown
    finally:
        evil.shutdown()
    status, text = ask(server, "GET", "/api/station", {"X-Dotcal-Token": TOKEN})
    assert status == 200 and json.loads(text)["thresholds"] in (None, ""), text


def test_the_page_carries_its_token_and_shows_a_missing_camera(guarded: tuple[StationServer, Path]) -> None:
    server, db = guarded
    with open_store(db) as log:
        log.set_station_thresholds("line1-st3", "rms<0.08,views>=12")
    with browser_page() as (page, errors):
        page.goto(server.url)
        page.wait_for_function(
            "() => document.querySelector('#cam0 .status')?.textContent === 'disconnected'"
        )
        assert "no such port" in page.inner_text("#cam0 .message")
        page.wait_for_function("() => document.querySelector('#thresholds').value === 'rms<0.08,views>=12'")
        assert page.inner_text("#station-name") == "· line1-st3"
        # the product page keeps no test hooks unless its address asks for them
        assert page.evaluate("() => window.dotcalStation === undefined")
        # the thresholds are edited from the keyboard, through the page's own guarded POST
        focus_with_keyboard(page, "#thresholds")
        page.keyboard.press("Control+A")
        page.keyboard.type("rms<0.07,views>=10")
        page.keyboard.press("Enter")
        page.wait_for_function(
            "() => /saved: rms<0.07,views>=10/.test(document.querySelector('#thresholds-state').textContent)"
        )
        shot(page, "09-no-camera")
        assert errors == [], errors
    with open_store(db) as log:
        assert log.station_thresholds("line1-st3") == "rms<0.07,views>=10"


def test_options_that_cannot_work_are_refused_before_starting(tmp_path: Path) -> None:
    base = ["ui", "--port", str(tmp_path / "p"), "--target", TARGET, "--no-browser"]
    cases = [
        (["--address", "0.0.0.0"], "needs --token"),
        (["--preview-width", "5000"], "outside 16..1024"),
        (["--preview-rate", "0"], "outside 1..10000"),
        (["--target", "dots:1x1:5"], "target"),
    ]
    for extra, text in cases:
        result = CliRunner().invoke(main, base + extra)
        assert result.exit_code != 0 and text in result.output, (extra, result.output)
    result = CliRunner().invoke(main, ["ui", "--target", TARGET, "--no-browser"])
    assert result.exit_code == 2 and "--port" in result.output


def test_every_answer_forbids_framing_and_reports_stay_in_their_folder(
    guarded: tuple[StationServer, Path],
) -> None:
    server, _ = guarded
    token = {"X-Dotcal-Token": TOKEN}
    host, port = server.base.removeprefix("http://").rsplit(":", 1)
    for path in ("/", "/static/station.js", "/api/history", "/reports/x/report.html"):
        conn = http.client.HTTPConnection(host, int(port), timeout=30)
        conn.request("GET", path, headers=token)
        answer = conn.getresponse()
        answer.read()
        conn.close()
        assert answer.getheader("X-Frame-Options") == "DENY", path
        assert "frame-ancestors 'none'" in (answer.getheader("Content-Security-Policy") or ""), path
        assert answer.getheader("Referrer-Policy") == "no-referrer", path
    for path in ("/reports/../station.db", "/reports/%2e%2e/station.db", "/reports/a/..%2fstation.db"):
        assert ask(server, "GET", path, token)[0] == 404, path


def test_what_needs_the_camera_is_refused_while_it_is_away(guarded: tuple[StationServer, Path]) -> None:
    server, _ = guarded
    good = {"X-Dotcal-Token": TOKEN, "X-Dotcal-CSRF": csrf_of(server), "Content-Type": "application/json"}
    for action in ("flash", "verify", "calibrate"):
        status, text = ask(server, "POST", f"/api/cameras/0/{action}", good, {})
        assert status == 409 and "not connected" in text, (action, status, text)
    # a preview outside the protocol's limits is refused before the camera is asked
    for body, word in (
        ({"width": 5000, "rate_mfps": 1000}, "width"),
        ({"width": 320, "rate_mfps": 0}, "rate"),
    ):
        status, text = ask(server, "POST", "/api/cameras/0/preview", good, body)
        assert status == 400 and word in text, (body, status, text)
    assert ask(server, "POST", "/api/cameras/7/flash", good, {})[0] == 404
    assert ask(server, "POST", "/api/cameras/0/format", good, {})[0] == 404
