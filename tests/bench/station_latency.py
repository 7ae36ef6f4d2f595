"""The preview's latency to the operator's eyes, for `make bench-station`: `dotcal ui` on
one emulated camera, its page in Debian's chromium, and the wall-clock times the page
keeps for every preview it paints (window.dotcalStation.paints) beside the host's times
for the same frame: the preview asked for (PREVIEW sent), the frame's DOTS taken off the
link, the preview handed to the web server. Host and browser share this machine's clock.
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py"))

from emu_util import DEFAULT_SCENARIO, Emulator  # noqa: E402
from station_browser import StationServer, browser_page  # noqa: E402

PAINTS = 60
#: Sizes picked in the page, in turn, ASKS times each (the medium first: the default is large).
SIZES = [("medium (320 px, 2/s)", 2592 // 9), ("large (640 px, 5/s)", 2592 // 5)]
ASKS = 3


def percentile(values: list[float], q: float) -> float:
    """The value at fraction q of the sorted values (nearest rank)."""
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def measure(scenario_path: Path = DEFAULT_SCENARIO, paints: int = PAINTS) -> dict[str, Any]:
    """Latencies (ms) and the painted preview rate of one camera's panel."""
    scenario = json.loads(scenario_path.read_text())
    with tempfile.TemporaryDirectory(prefix="bench-station-") as tmp:
        work = Path(tmp)
        with Emulator(work / "emu", work / "store", scenario_path) as emu:
            server = StationServer(
                ["--port", emu.port, "--target", scenario["target"], "--db", str(work / "log.db")]
                + ["--report-dir", str(work / "reports")]
            )
            try:
                with browser_page() as (page, errors):
                    page.goto(server.hooked_url)
                    page.wait_for_function(f"() => window.dotcalStation.paints.length >= {paints + 1}")
                    got = page.evaluate("() => window.dotcalStation.paints.slice()")
                    drawn = page.evaluate("() => window.dotcalStation.drawn[0]")
                    asks = [_ask_for_a_size(page, label, width) for label, width in SIZES * ASKS]
            finally:
                server.stop()
    first, rest = got[0], got[1 : paints + 1]
    span_s = (rest[-1]["painted_ms"] - rest[0]["painted_ms"]) / 1000.0
    link = [p["painted_ms"] - p["dots_at_ms"] for p in rest if p["dots_at_ms"] is not None]
    server_to_page = [p["painted_ms"] - p["sent_at_ms"] for p in rest]
    from_page = [a[0] for a in asks]
    from_request = [a[1] for a in asks]
    return {
        "page_to_pixels_ms": (statistics.median(from_page), max(from_page)),
        "request_to_pixels_ms": (statistics.median(from_request), max(from_request)),
        "preview": f"{drawn['width']} x {drawn['height']} (1/{drawn['scale']} of "
        f"{scenario['camera']['width']} x {scenario['camera']['height']})",
        "request_to_first_pixels_ms": first["painted_ms"] - first["requested_at_ms"],
        "dots_to_pixels_ms": (statistics.median(link), percentile(link, 0.95)),
        "server_to_pixels_ms": (statistics.median(server_to_page), percentile(server_to_page, 0.95)),
        "painted_per_s": (len(rest) - 1) / span_s if span_s > 0 else float("nan"),
        "console_errors": len(errors),
    }


def _ask_for_a_size(page: Any, label: str, width: int) -> tuple[float, float]:
    """Picks a preview size in the page, as the operator does; (ms from the choice, ms from
    the camera thread's PREVIEW request) to the first preview of that width painted."""
    t0 = page.evaluate("() => performance.timeOrigin + performance.now()")
    page.select_option("#cam0-preview", label=label)
    page.wait_for_function(
        "([t0, w]) => window.dotcalStation.paints.some(p => p.painted_ms > t0 && p.width === w)",
        arg=[t0, width],
    )
    first = page.evaluate(
        "([t0, w]) => window.dotcalStation.paints.find(p => p.painted_ms > t0 && p.width === w)", [t0, width]
    )
    return first["painted_ms"] - t0, first["painted_ms"] - first["requested_at_ms"]


def page_latency_rows() -> list[tuple[str, str]]:
    """The bench's rows: what is measured, and its figure."""
    m = measure()
    return [
        ("preview size", m["preview"]),
        (
            f"a new size picked in the page to its first pixels (median / max of {len(SIZES) * ASKS})",
            "{:.0f} / {:.0f} ms".format(*m["page_to_pixels_ms"]),
        ),
        (
            "  of that: the PREVIEW request to those pixels (median / max)",
            "{:.0f} / {:.0f} ms".format(*m["request_to_pixels_ms"]),
        ),
        (
            "the first preview request to pixels, at start-up (renderer warming up)",
            f"{m['request_to_first_pixels_ms']:.0f} ms",
        ),
        (
            "frame's DOTS on the host to its preview's pixels in the page (median / p95)",
            "{:.0f} / {:.0f} ms".format(*m["dots_to_pixels_ms"]),
        ),
        (
            "preview handed to the server to pixels in the page (median / p95)",
            "{:.1f} / {:.1f} ms".format(*m["server_to_pixels_ms"]),
        ),
        ("previews painted per second", f"{m['painted_per_s']:.2f}"),
        ("console errors in the page", str(m["console_errors"])),
    ]


if __name__ == "__main__":
    t0 = time.monotonic()
    for name, value in page_latency_rows():
        print(f"{name:80s} {value}")
    print(f"({time.monotonic() - t0:.0f} s)")
