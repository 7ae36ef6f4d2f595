"""The browser station under test: `dotcal ui` started as the operator starts it, and
Debian's chromium (found on PATH) driven by Playwright (its own browser download is not used).

A missing chromium fails the test naming it (`make deps` installs it); it never skips."""

from __future__ import annotations

import os
import re
import select
import shutil
import signal
import subprocess
import sys
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

from emu_util import EVENT_TIMEOUT_S, ROOT

#: The browser: $DOTCAL_CHROMIUM, else the `chromium` on PATH (Debian's package, which
#: `make deps` installs).
CHROMIUM_ENV = "DOTCAL_CHROMIUM"
SHOTS = ROOT / "build" / "station-shots"
#: Bounds on waits for the page (ms): they only catch a hang.
PAGE_TIMEOUT_MS = 240_000
MAX_TABS = 300


class StationServer:
    """`dotcal ui ...` in a process of its own; `url` is the address it printed."""

    def __init__(self, args: Sequence[str], env: dict[str, str] | None = None) -> None:
        dotcal = Path(sys.executable).with_name("dotcal")
        cmd = [str(dotcal), "ui", "--no-browser", "--http-port", "0", *args]
        # a file, not a pipe: a server that writes much to stderr must not block on it
        self._stderr = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115 (lives as long as the server)
        self.proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=self._stderr, text=True, env=env or os.environ.copy()
        )
        assert self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], EVENT_TIMEOUT_S)
        line = self.proc.stdout.readline() if ready else ""
        found = re.search(r"http://\S+", line)
        if not found:
            self.stop()
            pytest.fail(f"dotcal ui did not start: {line!r} {self.stderr}", pytrace=False)
        self.url = found.group(0)
        self.base = self.url.split("?", 1)[0].rstrip("/")

    @property
    def hooked_url(self) -> str:
        """The page's address asking for its test hooks (window.dotcalStation: what it drew)."""
        return self.url + ("&" if "?" in self.url else "?") + "test-hooks"

    @property
    def stderr(self) -> str:
        self._stderr.seek(0)
        return self._stderr.read()

    def stop(self) -> int | None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        return self.proc.returncode


def chromium_path() -> str:
    found = os.environ.get(CHROMIUM_ENV) or shutil.which("chromium")
    if not found or not os.access(found, os.X_OK):
        pytest.fail(
            f"no chromium on PATH (nor ${CHROMIUM_ENV}): run `make deps` (it installs Debian's chromium)",
            pytrace=False,
        )
    return found


@contextmanager
def browser_page(width: int = 1400, height: int = 1100) -> Iterator[tuple[Any, list[str]]]:
    """A chromium page and the list its console errors and page errors go into."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        # --no-sandbox: CI runs as root, where chromium's sandbox refuses to start
        browser = p.chromium.launch(executable_path=chromium_path(), args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            page.set_default_timeout(PAGE_TIMEOUT_MS)
            errors: list[str] = []
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(f"page error: {e}"))
            yield page, errors
        finally:
            browser.close()


def wait_drawn_on(page: Any, cameras: Sequence[int], condition: str, arg: Any = None) -> list[dict[str, Any]]:
    """What the page drew for each of `cameras` (with that preview's pixels) at the first
    moment the JavaScript `condition` held for all of them: an expression of `d`, one
    camera's drawing (window.dotcalStation.drawn[c]), and `arg`. The drawings returned are
    the ones the condition was seen to hold for, taken in that same moment."""
    handle = page.wait_for_function(
        f"""([cameras, arg]) => {{
            const all = cameras.map((c) => window.dotcalStation.drawn[c]);
            if (!all.every((d) => d && ({condition}))) return false;
            return all.map((d) => ({{ ...d, pixels: Array.from(d.pixels) }}));
        }}""",
        arg=[list(cameras), arg],
    )
    return handle.json_value()


def wait_state(page: Any, camera: int, condition: str, arg: Any = None) -> dict[str, Any]:
    """The state of `camera`'s panel the page held at the first moment the JavaScript
    `condition` (an expression of `s`, that state, and `arg`) held for it."""
    handle = page.wait_for_function(
        f"""([camera, arg]) => {{
            const s = window.dotcalStation.state(camera);
            return s && ({condition}) ? s : false;
        }}""",
        arg=[camera, arg],
    )
    return handle.json_value()


def shot(page: Any, name: str) -> Path:
    SHOTS.mkdir(parents=True, exist_ok=True)
    path = SHOTS / f"{name}.png"
    page.screenshot(path=str(path), full_page=True)
    return path


def focus_with_keyboard(page: Any, selector: str) -> None:
    """Tabs through the page until `selector` has the focus; fails when it never does."""
    for _ in range(MAX_TABS):
        if page.evaluate("s => document.activeElement?.matches(s) ?? false", selector):
            return
        page.keyboard.press("Tab")
    pytest.fail(f"{selector} cannot be reached with the Tab key", pytrace=False)


def press_with_keyboard(page: Any, selector: str) -> None:
    """Tabs to `selector` and presses Enter: the control is reachable and works from the
    keyboard alone."""
    focus_with_keyboard(page, selector)
    page.keyboard.press("Enter")
