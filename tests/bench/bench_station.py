"""`make bench-station`: previews (PROTOCOL.md 3.7) do not slow the camera.

Runs build/bin/dotcam-emu on the default scenario (boards/emulator: the seed
paper's 2592x1944 camera) and on the tests' small 800x600 camera, streams
free-running over the pty and prints, in one run:

1. the DOTS frame rate with previews off, with the host's default for a pty
   or USB (preview.FAST_LINK) and with its default for a 921600-baud UART
   (preview.UART_921600), in alternating rounds so that the load of this
   shared machine drifting does not pass for a drop; the acceptance is a
   drop of at most 10 % (printed, not asserted);
2. on the host, the time from a PREVIEW request being answered to the first
   whole preview, and from a frame's DOTS arriving to its preview being
   whole, measured on the same runs;
3. beside OpenCV, on frames the emulator rendered and previewed: the
   camera's box downscale done by the host with numpy (equal to the
   camera's preview, checked) against cv2.resize(INTER_AREA), and
   cv2.findCirclesGrid on the full frame and on the preview, so what
   detecting on previews would cost and lose is on the same page.

Each section is a function of `SECTIONS`; more can be appended.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from rich.console import Console
from rich.table import Table

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py"))

from dotcal import _native
from dotcal.device.link import Session
from dotcal.device.preview import FAST_LINK, OFF, UART_921600, Preview, PreviewSettings
from emu_util import DEFAULT_SCENARIO, EMU, EVENT_TIMEOUT_S, TEST_SCENARIO, Emulator
from station_latency import percentile
from test_preview import box_downscale  # PROTOCOL.md 3.7's rule, with numpy

#: The acceptance: previews may cost the detection rate this fraction at most.
MAX_DROP = 0.10
#: Frames after a stream starts (the renderer builds its ray cache) and after
#: a preview request (the link settles) that are not counted.
WARMUP_STREAM, WARMUP_SWITCH = 8, 3
#: How long one read of the link may wait for its first byte. The read
#: (Session._poll, which drain() calls) returns as soon as a byte is there,
#: so arrivals are stamped at once; drain(0) in a loop would do the same by
#: spinning on one of this machine's two cores, which the camera needs.
POLL_S = 0.05

SETTINGS: dict[str, PreviewSettings] = {"off": OFF, "FAST_LINK": FAST_LINK, "UART_921600": UART_921600}


def load_scenarios() -> dict[str, dict[str, Any]]:
    return {
        "default 2592x1944": json.loads(DEFAULT_SCENARIO.read_text()),
        "test 800x600": json.loads(json.dumps(TEST_SCENARIO)),
    }


# ---- reading the link with arrival times ------------------------------------------------------
class Tap:
    """Reads a session's link and stamps each DOTS and each whole preview with
    the host's time.monotonic() of the read that completed it."""

    def __init__(self, s: Session) -> None:
        self.s = s
        self.dots: list[tuple[float, dict[str, Any]]] = []
        self.previews: list[tuple[float, Preview]] = []

    def pump(self) -> None:
        # Session keeps at most 64 DOTS and 4 previews; emptying them after
        # every read keeps them all, in order, with their times.
        self.s._poll(POLL_S)
        now = time.monotonic()
        while self.s.dots:
            self.dots.append((now, self.s.dots.popleft().fields))
        while self.s.previews:
            self.previews.append((now, self.s.previews.popleft()))

    def wait_dots(self, n: int) -> None:
        """Reads until n DOTS in all have come since the last reset."""
        deadline = time.monotonic() + EVENT_TIMEOUT_S * max(1, n // 10)
        while len(self.dots) < n:
            if time.monotonic() > deadline:
                raise RuntimeError(f"{self.s.port}: {n - len(self.dots)} DOTS missing after the deadline")
            self.pump()

    def reset(self) -> None:
        self.dots.clear()
        self.previews.clear()


# ---- section 1 and 2: one emulator per scenario, runs with previews off and on ---------------
@dataclass
class Run:
    scenario: str
    setting: str
    round: int
    frames: int
    host_s: float
    camera_s: float
    link_bytes: int
    previews: int
    previews_stopped_short: int
    stats_dropped: int
    detect_ms: float
    size: tuple[int, int]
    request_to_first_s: float | None
    dots_to_preview_s: list[float] = field(default_factory=list)

    @property
    def fps(self) -> float:
        return self.frames / self.host_s

    @property
    def fps_camera(self) -> float:
        return self.frames / self.camera_s


def one_run(s: Session, tap: Tap, scenario: str, setting: str, rnd: int, frames: int) -> Run:
    # STATS is asked for outside the counted frames: what arrives during a
    # request is read by the request, and would be stamped late.
    before = s.stats()
    size = s.request_preview(SETTINGS[setting])
    t_request = time.monotonic()
    s.dots.clear()
    tap.reset()
    tap.wait_dots(WARMUP_SWITCH)
    first_t, first = tap.dots[WARMUP_SWITCH - 1]
    bytes0, dropped0 = s.bytes_received, s.preview_frames.dropped
    tap.wait_dots(WARMUP_SWITCH + frames)
    last_t, last = tap.dots[WARMUP_SWITCH - 1 + frames]
    link_bytes = s.bytes_received - bytes0
    after = s.stats()
    done_frames = after["frames"] - before["frames"]
    detect_us = after["detect_mean_us"] * after["frames"] - before["detect_mean_us"] * before["frames"]
    arrived = {d["frame_id"]: t for t, d in tap.dots}
    whole = [(t, p) for t, p in tap.previews if (p.width, p.height) == size]
    counted = [(t, p) for t, p in whole if first_t < t <= last_t]
    return Run(
        scenario=scenario,
        setting=setting,
        round=rnd,
        frames=frames,
        host_s=last_t - first_t,
        camera_s=(last["timestamp_us"] - first["timestamp_us"]) / 1e6,
        link_bytes=link_bytes,
        previews=len(counted),
        previews_stopped_short=s.preview_frames.dropped - dropped0,
        stats_dropped=after["dropped"] - before["dropped"],
        detect_ms=detect_us / max(1, done_frames) / 1e3,
        size=size,
        request_to_first_s=whole[0][0] - t_request if whole and setting != "off" else None,
        dots_to_preview_s=[t - arrived[p.frame_id] for t, p in whole if p.frame_id in arrived],
    )


def measure_scenario(
    name: str, scenario: dict[str, Any], rounds: int, frames: int, stream_mfps: int, workdir: Path
) -> list[Run]:
    runs: list[Run] = []
    with Emulator(workdir, workdir / "store", scenario) as emu, Session(emu.port) as s:
        pinned = pin_apart(emu.proc.pid)
        tap = Tap(s)
        s.set_target(scenario["target"])
        s.start_stream(max_rate_mfps=stream_mfps)
        tap.wait_dots(WARMUP_STREAM)
        for rnd in range(rounds):
            # Every other round runs its settings backwards, so that no
            # setting always follows another.
            order = list(SETTINGS) if rnd % 2 == 0 else list(reversed(SETTINGS))
            for setting in order:
                runs.append(one_run(s, tap, name, setting, rnd, frames))
        s.stop_preview()
        s.stop_stream()
    if pinned:
        os.sched_setaffinity(0, pinned)
    return runs


def pin_apart(camera_pid: int) -> set[int] | None:
    """The emulated camera on a core of its own and this host on the others, as a real
    camera has its own processor: otherwise the host's reading of the previews (and the
    pty's kernel work) takes its time from the camera's core, and the bench measures this
    machine's sharing rather than the camera. Returns the host's former cores (None when
    there is only one core: nothing to pin)."""
    cores = sorted(os.sched_getaffinity(0))
    if len(cores) < 2:
        return None
    os.sched_setaffinity(camera_pid, {cores[-1]})
    os.sched_setaffinity(0, set(cores[:-1]))
    return set(cores)


def read_pgm(path: Path) -> np.ndarray:
    data = path.read_bytes()
    magic, dims, maxval, pixels = data.split(b"\n", 3)
    w, h = (int(v) for v in dims.split())
    if magic != b"P5" or maxval != b"255" or len(pixels) != w * h:
        raise RuntimeError(f"{path}: not an 8-bit binary PGM of {w}x{h}")
    return np.frombuffer(pixels, dtype=np.uint8).reshape(h, w)


def capture_previewed_frames(
    scenario: dict[str, Any], n: int, workdir: Path
) -> list[tuple[np.ndarray, Preview, dict[str, Any]]]:
    """n frames the emulator rendered, each with the FAST_LINK preview the
    camera sent of it and the renderer's truth."""
    frames_dir = workdir / "frames"
    frames_dir.mkdir(parents=True)
    got: list[Preview] = []
    with (
        Emulator(workdir, workdir / "store", scenario, extra=["--frames", str(frames_dir)]) as emu,
        Session(emu.port) as s,
    ):
        s.set_target(scenario["target"])
        # Capped at the preview rate, so that nearly every frame written
        # (5 MB each at 2592x1944) is one previewed.
        s.start_stream(max_rate_mfps=FAST_LINK.max_rate_mfps)
        s.request_preview(FAST_LINK)
        while len(got) < n:
            got.append(s.next_preview(timeout=EVENT_TIMEOUT_S))
        s.stop_stream()
        truth = emu.truth()
    return [(read_pgm(frames_dir / f"{p.frame_id}.pgm"), p, truth[p.frame_id]) for p in got]


def median_ms(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times), out


def circles(img: np.ndarray, cols: int, rows: int) -> tuple[float, np.ndarray | None]:
    params = cv2.SimpleBlobDetector_Params()
    params.maxArea = 1e6
    blob = cv2.SimpleBlobDetector_create(params)
    t0 = time.perf_counter()
    ok, centres = cv2.findCirclesGrid(img, (cols, rows), flags=cv2.CALIB_CB_SYMMETRIC_GRID, blobDetector=blob)
    ms = (time.perf_counter() - t0) * 1e3
    return ms, centres.reshape(-1, 2) if ok else None


def centre_error_px(centres: np.ndarray, truth: dict[str, Any]) -> float:
    """Median distance (sensor px) from each centre found to the nearest true dot centre."""
    true = np.array([[d[2], d[3]] for d in truth["dots"] if d[8] == 1])
    dist = np.linalg.norm(centres[:, None, :] - true[None, :, :], axis=2).min(axis=1)
    return float(np.median(dist))


def side_by_side(scenario: dict[str, Any], n: int, workdir: Path) -> dict[str, Any]:
    shots = capture_previewed_frames(scenario, n, workdir)
    cols, rows = (int(v) for v in scenario["target"].split(":")[1].split("x"))
    box_ms, area_ms, area_diff, equal = [], [], 0, 0
    full_ms, prev_ms, det_ms = [], [], []
    full_err, prev_err = [], []
    for img, p, truth in shots:
        f = p.scale
        ms, ours = median_ms(lambda img=img, f=f: box_downscale(img, f), 5)
        box_ms.append(ms)
        equal += int(np.array_equal(ours, p.image))
        crop = img[: p.height * f, : p.width * f]
        ms, area = median_ms(
            lambda crop=crop, p=p: cv2.resize(crop, (p.width, p.height), interpolation=cv2.INTER_AREA), 5
        )
        area_ms.append(ms)
        area_diff = max(area_diff, int(np.abs(area.astype(np.int16) - p.image.astype(np.int16)).max()))
        ms, found = circles(img, cols, rows)
        full_ms.append(ms)
        if found is not None:
            full_err.append(centre_error_px(found, truth))
        ms, found = circles(np.ascontiguousarray(p.image), cols, rows)
        prev_ms.append(ms)
        if found is not None:
            prev_err.append(centre_error_px(found * f + (f - 1) / 2, truth))
        det_ms.append(float(_native.detect(img, scenario["target"])["detect_ms"]))
    img0, p0, _ = shots[0]
    return {
        "n": len(shots),
        "sizes": f"{img0.shape[1]}x{img0.shape[0]} -> {p0.width}x{p0.height} (/{p0.scale})",
        "equal": equal,
        "box_ms": statistics.median(box_ms),
        "area_ms": statistics.median(area_ms),
        "area_diff": area_diff,
        "full_ms": statistics.median(full_ms),
        "prev_ms": statistics.median(prev_ms),
        "full_err": full_err,
        "prev_err": prev_err,
        "det_ms": statistics.median(det_ms),
    }


# ---- sections ----------------------------------------------------------------------------------
@dataclass
class Bench:
    """What the sections share: options, a scratch folder, the console, and
    the emulator runs (measured once, by the first section that needs them)."""

    args: argparse.Namespace
    tmp: Path
    console: Console
    scenarios: dict[str, dict[str, Any]]
    failures: list[str] = field(default_factory=list)  # acceptance lines that FAILed

    @cached_property
    def runs(self) -> list[Run]:
        out: list[Run] = []
        for k, (name, scenario) in enumerate(self.scenarios.items()):
            out += measure_scenario(
                name,
                scenario,
                self.args.rounds,
                self.args.frames,
                self.args.stream_mfps,
                self.tmp / f"rate{k}",
            )
        return out


def frame_rate_section(b: Bench) -> None:
    stream = f"stream capped at {b.args.stream_mfps / 1000:g} fps" if b.args.stream_mfps else "free-running"
    t = Table(
        title=f"DOTS frame rate, {stream}, previews off and on ({b.args.rounds} alternating rounds "
        f"of {b.args.frames} frames; acceptance: a drop of at most {MAX_DROP:.0%})"
    )
    for col in (
        "scenario",
        "previews",
        "DOTS/s per round",
        "median",
        "camera clock",
        "drop",
        "acceptance",
        "previews/s",
        "link KB/s",
        "detect ms",
        "dropped",
    ):
        t.add_column(col, justify="right")
    short: list[str] = []
    for name in b.scenarios:
        off = statistics.median(r.fps for r in b.runs if r.scenario == name and r.setting == "off")
        for setting in SETTINGS:
            rs = [r for r in b.runs if r.scenario == name and r.setting == setting]
            fps = statistics.median(r.fps for r in rs)
            drop = 1 - fps / off
            host_s = sum(r.host_s for r in rs)
            verdict = "-" if setting == "off" else ("PASS" if drop <= MAX_DROP else "FAIL")
            if verdict == "FAIL":
                b.failures.append(f"{name}, {setting}: detection {drop:.1%} slower with previews")
            w, h = rs[0].size
            asked = SETTINGS[setting].max_rate_mfps / 1000
            got = sum(r.previews for r in rs) / host_s
            link = sum(r.link_bytes for r in rs) / host_s
            if setting != "off" and got < asked / 2 and asked * host_s >= 4:
                need = asked * w * h * (1 + 1 / 254)
                short.append(
                    f"{name}, {setting}: {got:.2f} of {asked:g} whole previews per second; the link carried "
                    f"{link / 1e3:.0f} KB/s, the previews alone need about {need / 1e3:.0f} KB/s"
                )
            t.add_row(
                name,
                setting if setting == "off" else f"{setting} {w}x{h}",
                " / ".join(f"{r.fps:.2f}" for r in sorted(rs, key=lambda r: r.round)),
                f"{fps:.2f}",
                f"{statistics.median(r.fps_camera for r in rs):.2f}",
                "-" if setting == "off" else f"{drop:+.1%}",
                verdict,
                "-" if setting == "off" else f"{got:.2f} of {asked:g}",
                f"{link / 1e3:.1f}",
                f"{statistics.median(r.detect_ms for r in rs):.1f}",
                str(sum(r.stats_dropped for r in rs)),
            )
    b.console.print(t)
    b.console.print(
        "DOTS/s: DOTS received per second of host time over the counted frames; camera clock: the same "
        "frames over their DOTS timestamps; drop: against the median with previews off; detect ms and "
        "dropped: the camera's STATS over the run."
    )
    for line in short:
        b.console.print(f"[bold]previews stopped short[/bold]: {line}")


def host_latency_section(b: Bench) -> None:
    t = Table(title="preview latency on the host (the runs above; ms)")
    for col in (
        "scenario",
        "previews",
        "request -> first whole",
        "DOTS -> its preview whole: median",
        "p95",
        "max",
        "previews",
        "stopped short",
    ):
        t.add_column(col, justify="right")
    for name in b.scenarios:
        for setting in SETTINGS:
            if setting == "off":
                continue
            rs = [r for r in b.runs if r.scenario == name and r.setting == setting]
            first = [r.request_to_first_s * 1e3 for r in rs if r.request_to_first_s is not None]
            lat = [x * 1e3 for r in rs for x in r.dots_to_preview_s]
            t.add_row(
                name,
                setting,
                f"{statistics.median(first):.0f} (max {max(first):.0f}, n={len(first)})" if first else "none",
                f"{statistics.median(lat):.1f}" if lat else "-",
                f"{percentile(lat, 0.95):.1f}" if lat else "-",
                f"{max(lat):.1f}" if lat else "-",
                str(len(lat)),
                str(sum(r.previews_stopped_short for r in rs)),
            )
    b.console.print(t)
    b.console.print(
        "request -> first whole: from request_preview() returning to the first whole preview of the size "
        "it answered, once per run; DOTS -> its preview whole: from a frame's DOTS being read to the last "
        "chunk of that frame's preview being read; stopped short: previews begun on the link but never "
        "finished (the camera drops the rest when the next one is due, PROTOCOL.md 3.7)."
    )


def opencv_section(b: Bench) -> None:
    results = {
        name: side_by_side(scenario, b.args.shots, b.tmp / f"shots{k}")
        for k, (name, scenario) in enumerate(b.scenarios.items())
    }
    names = list(results)
    t = Table(
        title="the emulator's rendered frames and their FAST_LINK previews, in this process (median ms/frame)"
    )
    t.add_column("", justify="left")
    for name in names:
        t.add_column(name, justify="right")

    def row(label: str, fmt: Callable[[dict[str, Any]], str]) -> None:
        t.add_row(label, *(fmt(results[n]) for n in names))

    def err(errs: list[float], n: int) -> str:
        return f"found {len(errs)}/{n}" + (f", centres {statistics.median(errs):.3f} px off" if errs else "")

    row("frame -> preview", lambda r: r["sizes"])
    row("camera's preview = numpy box mean", lambda r: f"{r['equal']}/{r['n']} frames")
    row("numpy box mean (the camera's rule)", lambda r: f"{r['box_ms']:.2f}")
    row("cv2.resize INTER_AREA", lambda r: f"{r['area_ms']:.2f} (max |diff| {r['area_diff']})")
    row("cv2.findCirclesGrid, full frame", lambda r: f"{r['full_ms']:.1f}")
    row("  its dots vs truth", lambda r: err(r["full_err"], r["n"]))
    row("cv2.findCirclesGrid, preview", lambda r: f"{r['prev_ms']:.1f}")
    row("  its dots vs truth (sensor px)", lambda r: err(r["prev_err"], r["n"]))
    row("dotcal detect (the camera's), full frame", lambda r: f"{r['det_ms']:.1f}")
    b.console.print(t)


def page_latency_section(b: Bench) -> None:
    """Request to pixels in the page: `dotcal ui` and chromium on the default camera."""
    from station_latency import page_latency_rows

    t = Table(title="dotcal ui: the preview in the browser (default camera, FAST_LINK, one panel)")
    t.add_column("measured", justify="left")
    t.add_column("", justify="right")
    for name, value in page_latency_rows():
        t.add_row(name, value)
    b.console.print(t)


#: The bench's sections in order; each takes the shared Bench.
SECTIONS: list[Callable[[Bench], None]] = [
    frame_rate_section,
    host_latency_section,
    opencv_section,
    page_latency_section,
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=60, help="frames counted per run")
    ap.add_argument(
        "--rounds",
        type=int,
        default=7,
        help="rounds of off / FAST_LINK / UART_921600 (short runs, many rounds: this machine's load drifts)",
    )
    ap.add_argument("--shots", type=int, default=5, help="frames captured for the OpenCV section")
    ap.add_argument("--only", choices=["default", "test"], help="one scenario instead of both")
    ap.add_argument(
        "--stream-mfps",
        type=int,
        default=0,
        help="cap the stream at this rate (frames per second x 1000); 0, the default, free-runs",
    )
    args = ap.parse_args()
    if not EMU.exists():
        sys.exit(f"{EMU} is not built: run `make firmware`")
    scenarios = load_scenarios()
    if args.only:
        scenarios = {k: v for k, v in scenarios.items() if k.startswith(args.only)}
    cv2.setNumThreads(1)
    with tempfile.TemporaryDirectory() as tmp:
        # Wide tables stay whole when the output is a file or a pipe.
        console = Console() if sys.stdout.isatty() else Console(width=170)
        bench = Bench(args, Path(tmp), console, scenarios)
        for section in SECTIONS:
            section(bench)
    if bench.failures:  # a bench that FAILs its acceptance says so in its exit status too
        sys.exit("FAIL: " + "; ".join(bench.failures))


if __name__ == "__main__":
    main()
