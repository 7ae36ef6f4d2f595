"""The station's web server: the page, its assets, one websocket that carries every
camera's state and previews, and the POSTs that act on a camera.

Safe by default:
- it listens on 127.0.0.1 unless told otherwise, and another address needs a token;
- with a token, every request carries it (the X-Dotcal-Token header, or ?token= for what
  the browser fetches by itself: the page, images, the websocket), else 401;
- on the loopback, a request naming another host (DNS rebinding) is refused;
- what changes anything is a POST with the page's own X-Dotcal-CSRF header and, when the
  browser says where it comes from (Origin, Sec-Fetch-Site), from this origin: a page of
  another site can neither read that header's value nor send it without a CORS preflight,
  which this server never grants. The websocket checks its Origin the same way.

Previews are never queued for a slow browser: each client keeps only the newest preview
and the newest state of each camera, and sends those when it can.

The station log is the one `dotcal ui` opened for its life (`job.log`, a StationLog): the
pages' requests and the cameras' runs share its SQLite connection or its pool of
PostgreSQL connections. A GET only reads it.
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import json
import re
import secrets
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar
from urllib.parse import quote

from aiohttp import WSMsgType, web

from dotcal.device.preview import MAX_CHUNK, OFF, PreviewError, PreviewSettings
from dotcal.storage import StorageError
from dotcal.ui.camera import CameraPanel, PreviewEvent, StationJob
from dotcal.ui.page import Action, page_constants

T = TypeVar("T")

#: Sent with every answer: the page is never framed by another site (whose clicks would be
#: same-origin to us), loads nothing from elsewhere, and its URLs (the token) go nowhere.
_SECURITY_HEADERS = {
    "X-Frame-Options": "DENY",
    "Content-Security-Policy": "default-src 'self'; img-src 'self' data:; connect-src 'self'; "
    "frame-ancestors 'none'; base-uri 'none'; form-action 'self'",
    "Referrer-Policy": "no-referrer",
    "X-Content-Type-Options": "nosniff",
}
_REPORT_FILE = re.compile(r"^[A-Za-z0-9_.-]+\.(png|html)$")
_LOOPBACK = ("127.0.0.1", "localhost", "[::1]", "::1")
HISTORY_ROWS = 50
#: The station log's PostgreSQL connections: enough for the cameras logging and a page or
#: two reading at once; a request beyond them waits for one instead of connecting again.
LOG_CONNECTIONS = 4


@dataclass(eq=False)  # each open page is its own, in a set
class _Client:
    """One open page: the newest state and preview of each camera, not yet sent."""

    states: dict[int, dict[str, Any]] = field(default_factory=dict)
    frames: dict[int, PreviewEvent] = field(default_factory=dict)
    ready: asyncio.Event = field(default_factory=asyncio.Event)


class Station:
    """The panels of one `dotcal ui` and the pages watching them."""

    def __init__(
        self, ports: Sequence[str], job: StationJob, *, host: str = "127.0.0.1", token: str | None = None
    ) -> None:
        if host not in _LOOPBACK and not token:
            raise ValueError(
                f"listening on {host} needs --token (anyone who can reach it could flash cameras)"
            )
        self.job, self.host, self.token = job, host, token
        self.csrf = secrets.token_urlsafe(24)
        self.panels = [CameraPanel(i, p, job, self._publish) for i, p in enumerate(ports)]
        self._clients: set[_Client] = set()
        self._loop: asyncio.AbstractEventLoop | None = None
        self.port = 0

    # ---- camera threads -> pages ------------------------------------------------------------
    def _publish(self, camera: int, event: dict[str, Any] | PreviewEvent) -> None:
        loop = self._loop
        if loop is not None and not loop.is_closed():
            with contextlib.suppress(RuntimeError):  # the loop closed meanwhile
                loop.call_soon_threadsafe(self._deliver, camera, event)

    def _deliver(self, camera: int, event: dict[str, Any] | PreviewEvent) -> None:
        for c in self._clients:
            if isinstance(event, PreviewEvent):
                c.frames[camera] = event
            else:
                c.states[camera] = event
            c.ready.set()

    # ---- the application --------------------------------------------------------------------
    def app(self) -> web.Application:
        app = web.Application(middlewares=[self._guard], client_max_size=64 * 1024)
        app.on_response_prepare.append(_secure)
        app.router.add_get("/", self._index)
        app.router.add_get("/static/{name}", self._static)
        app.router.add_get("/ws", self._websocket)
        app.router.add_get("/api/cameras/{camera}/views/{view}.png", self._thumbnail)
        app.router.add_post("/api/cameras/{camera}/{action}", self._act)
        app.router.add_get("/api/station", self._get_station)
        app.router.add_post("/api/station", self._set_station)
        app.router.add_get("/api/history", self._history)
        app.router.add_get("/reports/{run}/{name}", self._report_file)
        app.on_startup.append(self._on_startup)
        app.on_cleanup.append(self._on_cleanup)
        return app

    async def _on_startup(self, app: web.Application) -> None:
        self._loop = asyncio.get_running_loop()
        for p in self.panels:
            p.start()

    async def _on_cleanup(self, app: web.Application) -> None:
        await asyncio.gather(*(asyncio.to_thread(p.stop) for p in self.panels))

    @web.middleware
    async def _guard(self, request: web.Request, handler: Any) -> web.StreamResponse:
        host = request.host.rsplit(":", 1)[0] if not request.host.endswith("]") else request.host
        if self.host in _LOOPBACK and host not in _LOOPBACK:  # DNS rebinding: a page of host's
            raise _refusal(web.HTTPForbidden, f"this station answers to {self.host}, not {host}")
        if self.token is not None:
            given = request.headers.get("X-Dotcal-Token") or request.query.get("token") or ""
            if not hmac.compare_digest(given.encode(), self.token.encode()):
                raise _refusal(
                    web.HTTPUnauthorized, "this station needs its token: open the address `dotcal ui` printed"
                )
        if request.method == "POST" or request.path == "/ws":
            refusal = self._cross_site(request)
            if refusal:
                raise _refusal(web.HTTPForbidden, refusal)
        return await handler(request)

    def _cross_site(self, request: web.Request) -> str | None:
        origin = request.headers.get("Origin")
        if origin is not None and origin != f"{request.scheme}://{request.host}":
            return f"cross-site request from {origin} refused"
        if request.headers.get("Sec-Fetch-Site", "same-origin") not in ("same-origin", "none"):
            return "cross-site request refused"
        if request.method == "POST":
            given = request.headers.get("X-Dotcal-CSRF", "")
            if not hmac.compare_digest(given.encode(), self.csrf.encode()):
                return "request without the page's X-Dotcal-CSRF header refused"
        return None

    async def _index(self, request: web.Request) -> web.Response:
        query = f"?token={quote(self.token)}" if self.token else ""
        page = _asset("index.html").decode().replace("{{csrf}}", self.csrf).replace("{{query}}", query)
        return web.Response(text=page, content_type="text/html", headers=_NO_STORE)

    async def _static(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        types = {"station.js": "text/javascript", "station.css": "text/css"}
        if name not in types:
            raise web.HTTPNotFound()
        return web.Response(body=_asset(name), content_type=types[name], headers=_NO_STORE)

    def _panel(self, request: web.Request) -> CameraPanel:
        try:
            return self.panels[int(request.match_info["camera"])]
        except (ValueError, IndexError):
            raise web.HTTPNotFound(text="no such camera") from None

    async def _thumbnail(self, request: web.Request) -> web.Response:
        try:
            view = int(request.match_info["view"])
        except ValueError:
            raise web.HTTPNotFound() from None
        png = self._panel(request).thumbnail(view)
        if png is None:
            raise web.HTTPNotFound(text="no thumbnail for that view")
        return web.Response(body=png, content_type="image/png")

    async def _act(self, request: web.Request) -> web.Response:
        panel = self._panel(request)
        try:
            action = Action(request.match_info["action"])
        except ValueError:
            raise _refusal(
                web.HTTPNotFound,
                f"unknown action {request.match_info['action']!r}; one of {', '.join(Action)}",
            ) from None
        args: dict[str, Any] = {}
        body = await _json_body(request)
        if action is Action.DELETE_VIEW:
            view = body.get("view")
            if isinstance(view, bool) or not isinstance(view, int):
                raise _refusal(web.HTTPBadRequest, 'delete_view needs a JSON body {"view": N}')
            args["view"] = view
        if action is Action.PREVIEW:
            try:
                settings = PreviewSettings(body.get("width"), body.get("rate_mfps"), MAX_CHUNK)
            except PreviewError as exc:
                raise _refusal(web.HTTPBadRequest, str(exc)) from None
            if settings == OFF:
                raise _refusal(web.HTTPBadRequest, "a preview of width 0 is off: the station shows one")
            args = {"width": settings.max_width, "rate_mfps": settings.max_rate_mfps}
        if action.needs_camera and not panel.live:
            raise _refusal(
                web.HTTPConflict,
                f"{action}: camera {panel.index + 1} is {panel.state.get('status')}, not connected",
            )
        panel.command(action, **args)
        return web.json_response({"queued": action, "camera": panel.index})

    async def _get_station(self, request: web.Request) -> web.Response:
        log = self.job.log
        text = await _logged(log.thresholds)
        return web.json_response({"station": log.station, "thresholds": text, "given": log.accept})

    async def _set_station(self, request: web.Request) -> web.Response:
        from dotcal.calibration.accept import AcceptError, parse_accept

        body = await _json_body(request)
        text = body.get("thresholds")
        if not isinstance(text, str) or len(text) > 1000:
            raise _refusal(web.HTTPBadRequest, "thresholds must be a string such as 'rms<0.1,fx_std<0.5'")
        try:
            parse_accept(text)
        except AcceptError as exc:
            raise _refusal(web.HTTPBadRequest, str(exc)) from None
        log = self.job.log
        stored = await _logged(log.set_thresholds, text)
        return web.json_response({"station": log.station, "thresholds": stored})

    async def _history(self, request: web.Request) -> web.Response:
        """The station's last runs and what it flashed, newest first."""
        log = self.job.log
        rows = await _logged(log.history, HISTORY_ROWS)
        keys = ("time_utc", "kind", "serial", "result", "rms_px", "sequence", "operator", "failures")
        return web.json_response(
            {"station": log.station, "rows": [{k: r.get(k) for k in keys} for r in rows]}
        )

    async def _report_file(self, request: web.Request) -> web.FileResponse:
        run, name = request.match_info["run"], request.match_info["name"]
        if not (_REPORT_FILE.match(name) and re.fullmatch(r"[A-Za-z0-9_.-]+", run)) or ".." in run:
            raise web.HTTPNotFound()
        path = self.job.report_dir / run / name
        if not path.is_file():
            raise web.HTTPNotFound()
        return web.FileResponse(path)

    async def _websocket(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=4096)
        await ws.prepare(request)
        client = _Client()
        for p in self.panels:
            client.states[p.index] = dict(p.state)
        client.ready.set()
        self._clients.add(client)
        sender = asyncio.create_task(self._send(ws, client))
        try:
            async for msg in ws:  # the page sends nothing that matters; this notices it leaving
                if msg.type == WSMsgType.ERROR:
                    break
        finally:
            self._clients.discard(client)
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError, ConnectionError):  # the page went first
                await sender
        return ws

    async def _send(self, ws: web.WebSocketResponse, client: _Client) -> None:
        hello = {
            "type": "hello",
            "cameras": len(self.panels),
            "station": self.job.log.station,
            "constants": page_constants(),
        }
        await ws.send_str(json.dumps(hello))
        while not ws.closed:
            await client.ready.wait()
            client.ready.clear()
            states, client.states = client.states, {}
            frames, client.frames = client.frames, {}
            for state in states.values():
                await ws.send_str(json.dumps({"type": "state", **state}, default=_jsonable))
            for event in frames.values():
                head = json.dumps(event.header).encode()
                await ws.send_bytes(struct.pack("<I", len(head)) + head + event.pixels)


_NO_STORE = {"Cache-Control": "no-store"}


def _asset(name: str) -> bytes:
    return resources.files("dotcal.ui").joinpath("static", name).read_bytes()


def _refusal(kind: type[web.HTTPException], text: str) -> web.HTTPException:
    """An HTTP error to raise, with its reason as the page reads it ({"error": text})."""
    return kind(text=json.dumps({"error": text}), content_type="application/json")


async def _secure(request: web.Request, response: web.StreamResponse) -> None:
    """Every answer's headers, errors and the websocket's included, just before they go."""
    response.headers.update(_SECURITY_HEADERS)


async def _logged(call: Callable[..., T], *args: Any) -> T:
    """A call of the station log, off the event loop; a log that cannot answer is a 503."""
    try:
        return await asyncio.to_thread(call, *args)
    except StorageError as exc:
        raise _refusal(web.HTTPServiceUnavailable, str(exc)) from None


async def _json_body(request: web.Request) -> dict[str, Any]:
    if request.content_type != "application/json":
        raise _refusal(web.HTTPUnsupportedMediaType, "send JSON (Content-Type: application/json)")
    try:
        body = await request.json()
    except ValueError:
        raise _refusal(web.HTTPBadRequest, "the body is not JSON") from None
    if not isinstance(body, dict):
        raise _refusal(web.HTTPBadRequest, "the body must be a JSON object")
    return body


def _jsonable(value: Any) -> Any:
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "tolist"):
        return value.tolist()
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON")


async def serve(station: Station, port: int) -> web.AppRunner:
    """Starts the server on (station.host, port); port 0 takes a free one (station.port)."""
    runner = web.AppRunner(station.app(), access_log=None)
    await runner.setup()
    await web.TCPSite(runner, station.host, port).start()
    station.port = int(runner.addresses[0][1])  # the port bound, when 0 asked for any
    return runner
