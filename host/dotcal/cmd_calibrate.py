"""`dotcal calibrate --images`: detect the dots in image files, solve, report."""

from __future__ import annotations

import json
import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import click
from rich.console import Console
from rich.table import Table

from dotcal.calibrate import FIX_CHOICES, MODELS, calibrate_images
from dotcal.cli_options import db_option, station_option
from dotcal.live import Interrupted
from dotcal.live_calibrate import DEFAULT_USB_ID, CtrlC, MultiDisplay, calibrate_over_port, discover_ports

#: Exit status after Ctrl-C (128 + SIGINT, as a shell reports a process killed by it).
EXIT_INTERRUPTED = 130
#: After Ctrl-C, how long to wait for a camera that is not flashing to stop (it
#: looks at the cancel event at least every dotcal.live.CANCEL_POLL_S), and for
#: one that is flashing to finish its write and read-back.
STOP_GRACE_S = 2.0
FLASH_GRACE_S = 20.0

DOT_COLUMNS = ("file", "row", "col", "radius px", "radius mm", "u px", "v px", "X mm", "Y mm", "residual px")


def parse_fix(text: str) -> list[str]:
    """'aspect,k3' -> ['aspect', 'k3']; 'none' -> []."""
    items = [s.strip() for s in text.split(",") if s.strip()]
    if items == ["none"]:
        return []
    bad = [s for s in items if s not in FIX_CHOICES]
    if bad:
        choices = ", ".join(FIX_CHOICES)
        raise click.BadParameter(f"unknown item(s) {', '.join(bad)}; choose from {choices} or none")
    return items


def _pm(value: float, std: float | None, digits: int = 3) -> str:
    if std is None or not math.isfinite(std) or std == 0.0:
        return f"{value:.{digits}f}"
    return f"{value:.{digits}f} ± {std:.{digits}f}"


def print_summary(console: Console, result: dict[str, Any], pixel_um: float | None) -> None:
    cam, std = result["camera"], result["std"]
    t = Table(title=f"camera ({cam['model']}, {cam['width']}x{cam['height']})")
    t.add_column("parameter")
    t.add_column("value ± std", justify="right")
    for key in ("fx", "fy", "cx", "cy", "skew"):
        t.add_row(key, _pm(cam[key], std[key]))
    names = ["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"]
    for name, value, s in zip(names, cam["dist"], std["dist"], strict=False):
        t.add_row(name, _pm(value, s, 6))
    if pixel_um:
        fx_mm, fy_mm = cam["fx"] * pixel_um / 1000, cam["fy"] * pixel_um / 1000
        t.add_row("focal length mm", f"{fx_mm:.4f} (x) {fy_mm:.4f} (y)")
    console.print(t)

    f = Table(title="fit and the seed paper's figures")
    f.add_column("figure")
    f.add_column("value", justify="right")
    f.add_row("RMS residual, bias-corrected", f"{result['rms_px']:.4f} px")
    f.add_row("RMS residual, raw (centre projection)", f"{result['rms_raw_px']:.4f} px")
    f.add_row("bias correction", "on" if result["bias_corrected"] else "off")
    phys = result["physical_error_mm"]
    f.add_row(
        "physical error mean / RMS / max, mm", f"{phys['mean']:.4f} / {phys['rms']:.4f} / {phys['max']:.4f}"
    )
    if result["radius_std_px"] is not None:
        f.add_row(
            "dot radius mean ± std",
            f"{result['radius_mean_px']:.3f} ± {result['radius_std_px']:.4f} px, "
            f"{result['radius_mean_mm']:.4f} ± {result['radius_std_mm']:.4f} mm",
        )
    f.add_row("distortion (max radial)", f"{result['distortion_pct']:.4f} %")
    unc = result.get("model_uncertainty_px")
    if unc and unc["rms"] is not None:
        f.add_row(
            "expected model error over the image (RMS / max, rot-comp)",
            f"{unc['rms']:.4f} / {unc['max']:.4f} px ({unc['rms_rotation_compensated']:.4f} / "
            f"{unc['max_rotation_compensated']:.4f})",
        )
    used = sum(1 for v in result["views"] if v["used"])
    f.add_row("views used", f"{used} of {len(result['views'])}")
    outliers = sum(1 for d in result["dots"] if d["outlier"])
    f.add_row("outlier dots", str(outliers))
    console.print(f)

    w = Table(title="views, worst first")
    w.add_column("file")
    w.add_column("used")
    w.add_column("dots", justify="right")
    w.add_column("RMS px", justify="right")
    w.add_column("raw RMS px", justify="right")
    views = sorted(result["views"], key=lambda v: -(v["rms_px"] or -1.0))
    for v in views:
        w.add_row(
            Path(v["file"]).name,
            "yes" if v["used"] else f"no: {v.get('reason')}",
            str(v.get("dots", "")),
            f"{v['rms_px']:.4f}" if v["rms_px"] is not None else "-",
            f"{v['rms_raw_px']:.4f}" if v.get("rms_raw_px") is not None else "-",
        )
    console.print(w)
    outliers = sorted((d for d in result["dots"] if d["outlier"]), key=lambda d: -d["residual_px"])
    for d in outliers[:5]:
        console.print(
            f"[yellow]outlier:[/yellow] {Path(d['file']).name} row {d['row']} col {d['col']}: "
            f"{d['residual_px']:.3f} px"
        )
    for note in result["notes"]:
        console.print(f"[yellow]note:[/yellow] {note}")


def print_dots(console: Console, result: dict[str, Any]) -> None:
    """The seed paper's per-dot table (its table 5-1), with the residuals."""
    t = Table(title="dots")
    for col in DOT_COLUMNS:
        t.add_column(col, justify="right")

    def num(x: float | None, digits: int) -> str:
        return "-" if x is None else f"{x:.{digits}f}"

    for d in result["dots"]:
        t.add_row(
            Path(d["file"]).name,
            str(d["row"]),
            str(d["col"]),
            num(d["radius_px"], 3),
            num(d["radius_mm"], 4),
            num(d["u"], 3),
            num(d["v"], 3),
            num(d["x_mm"], 4),
            num(d["y_mm"], 4),
            num(d["residual_px"], 4),
        )
    console.print(t)


@click.command("calibrate", short_help="Calibrate from images or live over a port; flash the result.")
@click.option(
    "--images", "images", multiple=True, help="Image files (PNG/JPEG/PGM); more may follow as arguments."
)
@click.argument("more_images", nargs=-1, type=click.Path())
@click.option(
    "--port",
    "ports",
    multiple=True,
    help="Calibrate live over this camera's serial port (a device path or a pyserial URL) instead of images. "
    "Repeat for several cameras at once (concurrent; each judged, logged and flashed on its own).",
)
@click.option(
    "--all",
    "all_ports",
    is_flag=True,
    help="Calibrate every attached dotcal camera: the serial ports whose USB VID:PID is --usb-id.",
)
@click.option(
    "--usb-id",
    envvar="DOTCAL_USB_ID",
    default=DEFAULT_USB_ID,
    show_default=True,
    help="USB VID:PID (hex) that --all looks for; also read from $DOTCAL_USB_ID.",
)
@click.option("--target", required=True, help="Target spec, e.g. dots:8x6:24:d9.6 (lengths in mm).")
@click.option(
    "--views",
    type=click.IntRange(3, 500),
    default=20,
    show_default=True,
    help="With --port: views to collect.",
)
@click.option(
    "--average",
    "average_frames",
    type=click.IntRange(1, 100),
    default=8,
    show_default=True,
    help="With --port: still frames averaged into each view (the board held still); "
    "N frames have 1/sqrt(N) of one frame's detector noise. 1 takes single frames.",
)
@click.option(
    "--flash", is_flag=True, help="With --port: write the calibration into the camera and verify it."
)
@click.option("--yes", is_flag=True, help="With --flash: do not ask before writing.")
@click.option("--force", is_flag=True, help="With --flash: write even a calibration that FAILs --accept.")
@click.option("--model", type=click.Choice(MODELS), default="opencv5", show_default=True, help="Lens model.")
@click.option(
    "--fix",
    "fix_text",
    default="",
    help="Comma list of parameters to hold: aspect (fy = fx), skew, principal (image centre), "
    "tangential (p1 = p2 = 0), k3. Skew is held at 0, as in OpenCV, unless --free-skew.",
)
@click.option("--free-skew", is_flag=True, help="Estimate the skew too.")
@click.option("--no-bias-correction", is_flag=True, help="Take contour centres as the centres' images.")
@click.option("--robust", type=click.Choice(["huber", "cauchy"]), help="Robust loss; outliers are reported.")
@click.option("--robust-px", type=float, default=1.0, show_default=True, help="Scale of the robust loss, px.")
@click.option(
    "--pixel-um", type=float, default=None, help="Pixel pitch in micrometres, for the focal length in mm."
)
@click.option(
    "--accept",
    "accept_text",
    default=None,
    help="PASS/FAIL thresholds, e.g. 'rms<0.1,fx_std<0.5' (px); default: the station's own. "
    "`dotcal station --help` lists the metrics and units.",
)
@station_option
@click.option(
    "--serial", default=None, help="Camera serial for the station log (with --images; --port reads it)."
)
@db_option
@click.option(
    "--report", "report_dir", type=click.Path(file_okay=False), help="Write report.html and plots here."
)
@click.option("--out", "out_file", type=click.Path(dir_okay=False), help="Write the JSON result here.")
@click.option("--json", "as_json", is_flag=True, help="Print the JSON result instead of tables.")
@click.option("--dots", "show_dots", is_flag=True, help="Also print the per-dot table.")
def calibrate_command(
    images: tuple[str, ...],
    more_images: tuple[str, ...],
    ports: tuple[str, ...],
    all_ports: bool,
    usb_id: str,
    target: str,
    views: int,
    average_frames: int,
    flash: bool,
    yes: bool,
    force: bool,
    model: str,
    fix_text: str,
    free_skew: bool,
    no_bias_correction: bool,
    robust: str | None,
    robust_px: float,
    pixel_um: float | None,
    accept_text: str | None,
    station: str,
    serial: str | None,
    db_path: str | None,
    report_dir: str | None,
    out_file: str | None,
    as_json: bool,
    show_dots: bool,
) -> None:
    """Calibrate a camera from photos of a dot board, or live over its serial port.

    Detects the dots with the camera's own detector, solves with Zhang's
    initialisation and Levenberg-Marquardt with the circle-centre bias
    correction, and reports the intrinsics with their uncertainty. Every
    calibration is logged in the station database and judged PASS or FAIL
    by --accept; only a PASS is flashed, unless --force.

    \b
    Examples:
      dotcal calibrate --images a.png b.png c.png --target dots:8x6:24:d9.6
      dotcal calibrate --port /dev/ttyACM0 --target dots:8x6:24:d9.6 --flash
      dotcal calibrate --port /dev/ttyACM0 --port /dev/ttyACM1 --target dots:8x6:24:d9.6 --flash --yes
      dotcal calibrate --all --target dots:8x6:24:d9.6 --flash --yes

    Live, a terminal shows coverage bars (X, Y, size, skew), a map of the
    image regions that have had dots, the last frame's sharpness and a hint
    on where to move or tilt the board next; piped, one line per view.
    Several cameras run concurrently, one row each; the exit status is 1 if
    any of them does not PASS, and --json prints a list, one result per port.
    --all finds cameras by USB VID:PID (default 1d6b:0104, the Linux USB
    composite gadget the boards present; see --usb-id).
    """
    from dotcal.accept import AcceptError, parse_accept
    from dotcal.images import ImageLoadError
    from dotcal.link import LinkError
    from dotcal.station import log_calibration

    fix = parse_fix(fix_text)
    if free_skew and "skew" in fix:
        raise click.BadParameter("--free-skew contradicts --fix skew")
    if not free_skew and "skew" not in fix:
        fix.append("skew")
    paths = list(images) + list(more_images)
    if all_ports:
        if ports:
            raise click.UsageError("give --port or --all, not both")
        try:
            ports = tuple(discover_ports(usb_id))
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--usb-id") from exc
        if not ports:
            raise click.ClickException(
                f"--all: no serial port with USB id {usb_id} is attached; plug the cameras in, check "
                "`python -m serial.tools.list_ports -v`, or give --usb-id / --port"
            )
    if bool(paths) == bool(ports):
        raise click.UsageError("give either image files (--images) or a camera (--port), not both or neither")
    if len(set(ports)) != len(ports):
        raise click.UsageError("the same --port is given twice")
    if len(ports) > 1 and flash and not yes:
        raise click.UsageError("with several cameras, --flash needs --yes (there is no prompt per camera)")
    if (flash or yes or force) and not ports:
        raise click.UsageError("--flash, --yes and --force need a camera (--port)")
    if accept_text is not None:
        try:
            parse_accept(accept_text)
        except AcceptError as exc:
            raise click.BadParameter(str(exc), param_hint="--accept") from exc
    bias = not no_bias_correction
    verdicts: list[Any] = []
    db_lock = threading.Lock()  # the camera threads share one station database

    def judge(result: dict[str, Any], camera_serial: str, firmware: str | None) -> Any:
        with db_lock:
            _, verdict, thresholds = log_calibration(
                result,
                serial=camera_serial,
                station=station,
                accept=accept_text,
                db_path=db_path,
                firmware=firmware,
            )
        result["acceptance"] = {
            "passed": verdict.passed,
            "thresholds": thresholds,
            "failures": list(verdict.failures),
        }
        verdicts.append(verdict)
        return verdict

    ctrl_c = CtrlC()
    try:
        job = LiveJob(target, views, average_frames, flash, yes, force, model, fix, bias, judge)
        if len(ports) > 1:
            with ctrl_c:
                _calibrate_several(list(ports), job, as_json, out_file, report_dir, pixel_um, ctrl_c.event)
            return
        if ports:
            with ctrl_c:
                result = _calibrate_live(ports[0], job, ctrl_c=ctrl_c)
        else:
            result = calibrate_images(paths, target, model, fix, bias, robust, robust_px).result
            result["target"] = target
            judge(result, serial or "unknown", None)
    except (ValueError, ImageLoadError, LinkError, OSError) as exc:
        raise click.ClickException(str(exc)) from exc
    except Interrupted as exc:
        _exit_interrupted(f"{exc}; nothing flashed")
    except KeyboardInterrupt:
        _exit_interrupted("Ctrl-C again, not waiting for the cameras" if ports else "stopped")
    if pixel_um:
        cam = result["camera"]
        result["focal_length_mm"] = {"x": cam["fx"] * pixel_um / 1000, "y": cam["fy"] * pixel_um / 1000}
    text = json.dumps(result, indent=1)
    if out_file:
        Path(out_file).write_text(text + "\n")
    if report_dir:
        from dotcal.report import write_report

        write_report(result, Path(report_dir), verdict=verdicts[-1] if verdicts else None, pixel_um=pixel_um)
    if as_json:
        click.echo(text)
        return
    console = Console()
    if show_dots:
        print_dots(console, result)
    print_summary(console, result, pixel_um)
    _print_outcome(console, result, report_dir)
    if ctrl_c.event.is_set():  # pressed while the flash was under way: it was let finish
        flashed = (result.get("flash") or {}).get("written")
        _exit_interrupted(f"{ports[0]} had finished{' (flashed)' if flashed else ''} before it could stop")


def _exit_interrupted(text: str) -> NoReturn:
    """One line on stderr, exit status 130."""
    click.echo(f"interrupted (Ctrl-C): {text}", err=True)
    raise SystemExit(EXIT_INTERRUPTED)


@dataclass(frozen=True)
class LiveJob:
    """What every camera of one `calibrate --port` run is asked to do."""

    target: str
    views: int
    average_frames: int
    flash: bool
    yes: bool
    force: bool
    model: str
    fix: list[str]
    bias: bool
    judge: Any  # (result, serial, firmware) -> Verdict, logging it


def _calibrate_live(
    port: str,
    job: LiveJob,
    display: Any = None,
    ctrl_c: CtrlC | None = None,
    cancel: threading.Event | None = None,
) -> dict[str, Any]:
    """One camera; Ctrl-C (the `cancel` event, or ctrl_c's) raises Interrupted."""
    if ctrl_c is not None:
        cancel = ctrl_c.event

    def decide(question: str, result: dict[str, Any]) -> bool:
        verdict = job.judge(result, result.get("camera_serial", "unknown"), result.get("firmware"))
        if not verdict.passed and not job.force:
            result["flash"] = {"written": False, "reason": "FAIL: " + "; ".join(verdict.failures)}
            return False
        if job.yes:
            return True
        if ctrl_c is None:
            return click.confirm(question, default=False, err=True)
        try:
            with ctrl_c.raising():
                if ctrl_c.event.is_set():  # pressed since the last check: do not wait for a key
                    raise click.Abort
                return click.confirm(question, default=False, err=True)
        except (click.Abort, KeyboardInterrupt):  # KeyboardInterrupt: Ctrl-C just before the prompt
            if ctrl_c.event.is_set():
                raise Interrupted(f"{port}: stopped at the flash prompt") from None
            raise

    result = calibrate_over_port(
        port,
        job.target,
        job.views,
        flash=job.flash,
        confirm=decide,
        model=job.model,
        fix=job.fix,
        bias_correction=job.bias,
        average_frames=job.average_frames,
        display=display,
        cancel=cancel,
    )
    result["target"] = job.target
    if "acceptance" not in result:  # not flashing: judge and log all the same
        job.judge(result, result.get("camera_serial", "unknown"), result.get("firmware"))
    return result


def _print_outcome(console: Console, result: dict[str, Any], report_dir: str | None) -> None:
    acceptance = result.get("acceptance")
    if acceptance:
        if acceptance["passed"]:
            console.print(f"[green]PASS[/green] ({acceptance['thresholds'] or 'no thresholds set'})")
        else:
            console.print("[red]FAIL[/red]: " + "; ".join(acceptance["failures"]))
    flashed = result.get("flash")
    if flashed:
        if flashed.get("written"):
            console.print(
                f"flashed and read back identical: sequence {flashed['sequence']}, CRC {flashed['crc']}"
            )
        else:
            console.print(
                f"[yellow]not flashed[/yellow]{': ' + flashed['reason'] if 'reason' in flashed else ''}"
            )
    if report_dir:
        console.print(f"report: {Path(report_dir) / 'report.html'}")


class _Tracked:
    """Forwards to the shared display and remembers each camera's last state,
    so that after Ctrl-C the cameras that are flashing can be waited for."""

    def __init__(self, display: MultiDisplay) -> None:
        self.display = display
        self.states: dict[str, str] = {}

    def frame(self, port: str, guidance: Any, captured: bool) -> None:
        self.display.frame(port, guidance, captured)

    def state(self, port: str, text: str) -> None:
        self.states[port] = text
        self.display.state(port, text)


def _calibrate_several(
    ports: list[str],
    job: LiveJob,
    as_json: bool,
    out_file: str | None,
    report_dir: str | None,
    pixel_um: float | None,
    cancel: threading.Event,
) -> None:
    """One thread and one Session per camera; each is judged, logged and
    flashed on its own, and with report_dir gets its own report folder
    (named by its serial). Exits non-zero when any camera fails or errs.

    Ctrl-C sets `cancel`: every camera still collecting stops its stream and
    closes its port at its next frame, none is flashed after that, one already
    flashing finishes; then the cameras that had finished and those that were
    interrupted are named and the exit status is 130."""
    from dotcal.accept import Verdict
    from dotcal.link import LinkError
    from dotcal.report import write_report

    results: dict[str, dict[str, Any]] = {}

    def one(port: str, display: _Tracked) -> None:
        try:
            result = _calibrate_live(port, job, display=display, cancel=cancel)
        except Interrupted as exc:
            display.state(port, "interrupted")
            results[port] = {"port": port, "interrupted": _without_port(port, str(exc)), "acceptance": None}
            return
        except (ValueError, LinkError, OSError) as exc:
            display.state(port, f"error: {exc}")
            results[port] = {"port": port, "error": str(exc), "acceptance": None}
            return
        except Exception as exc:  # one camera's fault must not lose the others' results
            text = f"{port}: {type(exc).__name__}: {exc}"
            display.state(port, f"error: {text}")
            results[port] = {"port": port, "error": text, "acceptance": None}
            return
        passed = result["acceptance"]["passed"]
        display.state(port, "PASS" if passed else "FAIL")
        results[port] = result

    with MultiDisplay(Console(stderr=True), ports) as shared:
        display = _Tracked(shared)
        # daemon threads: after Ctrl-C, one stuck in a camera's timeout must not hold the exit
        threads = [threading.Thread(target=one, args=(p, display), daemon=True, name=p) for p in ports]
        for t in threads:
            t.start()
        _join(threads, cancel, display)
    interrupted = cancel.is_set()
    for p in ports:
        if p not in results:  # did not stop within the grace time
            results[p] = {
                "port": p,
                "interrupted": f"still {display.states.get(p, 'busy')}",
                "acceptance": None,
            }
    ordered = [results[p] for p in ports]
    for r in ordered:
        if report_dir and r.get("acceptance") is not None and not interrupted:
            acc = r["acceptance"]
            name = "".join(
                ch if ch.isalnum() or ch in "-_." else "_" for ch in r.get("camera_serial", r["port"])
            )
            verdict = Verdict(passed=acc["passed"], failures=list(acc["failures"]))
            r["report"] = str(write_report(r, Path(report_dir) / name, verdict=verdict, pixel_um=pixel_um))
    text = json.dumps(ordered, indent=1)
    if out_file:
        Path(out_file).write_text(text + "\n")
    if as_json:
        click.echo(text)
    else:
        _print_several(Console(), ordered)
    if interrupted:
        _exit_interrupted(_interrupt_summary(ordered, bool(report_dir)))
    failed = [r["port"] for r in ordered if not (r.get("acceptance") or {}).get("passed")]
    if failed:
        raise click.ClickException(
            f"{len(failed)} of {len(ordered)} cameras did not PASS: {', '.join(failed)}"
        )


def _join(threads: list[threading.Thread], cancel: threading.Event, display: _Tracked) -> None:
    """Waits for the camera threads; once cancelled, only so long (STOP_GRACE_S, or
    FLASH_GRACE_S for a camera that is flashing)."""
    stop_by: float | None = None
    while any(t.is_alive() for t in threads):
        if cancel.is_set() and stop_by is None:
            stop_by = time.monotonic() + STOP_GRACE_S
        if stop_by is not None:
            busy = [t for t in threads if t.is_alive()]
            flashing = [t for t in busy if display.states.get(t.name) == "flashing"]
            limit = stop_by + (FLASH_GRACE_S - STOP_GRACE_S if flashing else 0.0)
            if time.monotonic() > limit:
                return
        for t in threads:
            t.join(0.05)


def _without_port(port: str, text: str) -> str:
    return text.removeprefix(f"{port}: ")


def _interrupt_summary(results: list[dict[str, Any]], had_reports: bool) -> str:
    """Which cameras had finished (and how) and which were interrupted, on one line."""
    finished, stopped = [], []
    for r in results:
        if "interrupted" in r:
            stopped.append(f"{r['port']} ({r['interrupted']})")
        elif "error" in r:
            finished.append(f"{r['port']} (error)")
        else:
            verdict = "PASS" if r["acceptance"]["passed"] else "FAIL"
            flashed = ", flashed" if (r.get("flash") or {}).get("written") else ""
            finished.append(f"{r['port']} ({verdict}{flashed})")
    parts = [
        "finished: " + (", ".join(finished) or "none"),
        "interrupted: " + (", ".join(stopped) or "none"),
        "nothing flashed after the interrupt",
    ]
    if had_reports:
        parts.append("no reports written")
    return "; ".join(parts)


def _print_several(console: Console, results: list[dict[str, Any]]) -> None:
    t = Table(title="cameras")
    for col in ("port", "serial", "result", "RMS px", "fx", "fy", "flashed", "why"):
        t.add_column(col)
    for r in results:
        if "error" in r:
            t.add_row(r["port"], "-", "[red]ERROR[/red]", "-", "-", "-", "no", r["error"])
            continue
        if "interrupted" in r:
            t.add_row(r["port"], "-", "[yellow]INTERRUPTED[/yellow]", "-", "-", "-", "no", r["interrupted"])
            continue
        acc, cam, fl = r["acceptance"], r["camera"], r.get("flash") or {}
        t.add_row(
            r["port"],
            str(r.get("camera_serial")),
            "[green]PASS[/green]" if acc["passed"] else "[red]FAIL[/red]",
            f"{r['rms_px']:.4f}",
            f"{cam['fx']:.2f}",
            f"{cam['fy']:.2f}",
            "yes" if fl.get("written") else "no",
            "; ".join(acc["failures"]) or fl.get("reason", ""),
        )
    console.print(t)
