"""`dotcal calibrate`: from image files, or live over one or several cameras' ports."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, NoReturn

import click
from rich.console import Console

from dotcal.calibration.accept import AcceptError, parse_accept
from dotcal.calibration.solve import FIX_CHOICES, MODELS, calibrate_images
from dotcal.cli.calibrate_output import print_dots, print_outcome, print_several, print_summary
from dotcal.cli.interrupt import CtrlC
from dotcal.cli.options import (
    average_option,
    cameras_given,
    db_option,
    operator_option,
    station_option,
    target_option,
    usb_id_option,
)
from dotcal.live.capture import Interrupted
from dotcal.live.display import MultiDisplay
from dotcal.live.several import LiveJob, calibrate_camera, calibrate_several, interrupt_summary, write_reports
from dotcal.storage.station import StationLog, verdict_of

#: Exit status after Ctrl-C (128 + SIGINT, as a shell reports a process killed by it).
EXIT_INTERRUPTED = 130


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
@usb_id_option
@target_option
@click.option(
    "--views",
    type=click.IntRange(3, 500),
    default=20,
    show_default=True,
    help="With --port: views to collect.",
)
@average_option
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
@operator_option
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
@click.option(
    "--cross-validate",
    is_flag=True,
    help="Also solve two disjoint halves of the views (four fixed splits) and compare them with what "
    "their uncertainty predicts: a ratio near 1 is honest, far above 1 names the cause (noise or lens "
    "model). Needs 12 views or more.",
)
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
    operator: str,
    serial: str | None,
    db_path: str | None,
    report_dir: str | None,
    out_file: str | None,
    as_json: bool,
    show_dots: bool,
    cross_validate: bool,
) -> None:
    """Calibrate a camera from photos of a dot board, or live over its serial port.

    Detects the dots with the camera's own detector, solves with Zhang's
    initialisation and Levenberg-Marquardt with the circle-centre bias
    correction, and reports the intrinsics with their uncertainty. Every
    calibration is logged in the station log (--db) and judged PASS or FAIL
    by --accept; only a PASS is flashed, unless --force. A flash is logged
    too, once the camera has read it back identical: the exact record bytes,
    its sequence and CRC, the station and the operator.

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
    fix = parse_fix(fix_text)
    if free_skew and "skew" in fix:
        raise click.BadParameter("--free-skew contradicts --fix skew")
    if not free_skew and "skew" not in fix:
        fix.append("skew")
    paths = list(images) + list(more_images)
    ports = cameras_given(ports, all_ports, usb_id)
    if bool(paths) == bool(ports):
        raise click.UsageError("give either image files (--images) or a camera (--port), not both or neither")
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
    log = StationLog(station, accept_text, db_path, operator)
    judge = log.judge
    ctrl_c = CtrlC()
    try:
        job = LiveJob(
            target,
            views,
            average_frames,
            flash,
            yes,
            force,
            model,
            fix,
            bias,
            judge,
            log.flashed,
            cross_validate,
        )
        if len(ports) > 1:
            with ctrl_c:
                _calibrate_several(list(ports), job, as_json, out_file, report_dir, pixel_um, ctrl_c)
            return
        if ports:
            with ctrl_c:
                result = calibrate_camera(ports[0], job, ask=_prompt(ctrl_c), cancel=ctrl_c.event)
        else:
            result = calibrate_images(
                paths, target, model, fix, bias, robust, robust_px, cross_validate
            ).result
            result["target"] = target
            judge(result, serial or "unknown", None)
    except Interrupted as exc:
        _exit_interrupted(f"{exc}; nothing flashed")
    except KeyboardInterrupt:
        _exit_interrupted("Ctrl-C again, not waiting for the cameras" if ports else "stopped")
    finally:
        log.close()
    if pixel_um:
        cam = result["camera"]
        result["focal_length_mm"] = {"x": cam["fx"] * pixel_um / 1000, "y": cam["fy"] * pixel_um / 1000}
    text = json.dumps(result, indent=1)
    if out_file:
        Path(out_file).write_text(text + "\n")
    if report_dir:
        from dotcal.report.html import write_report

        write_report(result, Path(report_dir), verdict=verdict_of(result), pixel_um=pixel_um)
    if as_json:
        click.echo(text)
        return
    console = Console()
    if show_dots:
        print_dots(console, result)
    print_summary(console, result, pixel_um)
    print_outcome(console, result, report_dir)
    if ctrl_c.event.is_set():  # pressed while the flash was under way: it was let finish
        flashed = (result.get("flash") or {}).get("written")
        _exit_interrupted(f"{ports[0]} had finished{' (flashed)' if flashed else ''} before it could stop")


def _prompt(ctrl_c: CtrlC) -> Any:
    """The operator's yes or no before a flash; Ctrl-C at the prompt stops the run."""

    def ask(question: str, port: str) -> bool:
        try:
            with ctrl_c.raising():
                if ctrl_c.event.is_set():  # pressed since the last check: do not wait for a key
                    raise click.Abort
                return click.confirm(question, default=False, err=True)
        except (click.Abort, KeyboardInterrupt):  # KeyboardInterrupt: Ctrl-C just before the prompt
            if ctrl_c.event.is_set():
                raise Interrupted(f"{port}: stopped at the flash prompt") from None
            raise

    return ask


def _calibrate_several(
    ports: list[str],
    job: LiveJob,
    as_json: bool,
    out_file: str | None,
    report_dir: str | None,
    pixel_um: float | None,
    ctrl_c: CtrlC,
) -> None:
    """Every camera at once, one row each; with report_dir each gets its own report
    folder (named by its serial). Exits non-zero when any camera fails or errs, 130
    after Ctrl-C, naming the cameras that had finished and those interrupted."""
    with MultiDisplay(Console(stderr=True), ports) as display:
        results = calibrate_several(ports, job, display, ctrl_c.event)
    interrupted = ctrl_c.event.is_set()
    if report_dir and not interrupted:
        write_reports(results, report_dir, pixel_um)
    text = json.dumps(results, indent=1)
    if out_file:
        Path(out_file).write_text(text + "\n")
    if as_json:
        click.echo(text)
    else:
        print_several(Console(), results)
    if interrupted:
        _exit_interrupted(interrupt_summary(results, bool(report_dir)))
    failed = [r["port"] for r in results if not (r.get("acceptance") or {}).get("passed")]
    if failed:
        raise click.ClickException(
            f"{len(failed)} of {len(results)} cameras did not PASS: {', '.join(failed)}"
        )


def _exit_interrupted(text: str) -> NoReturn:
    """One line on stderr, exit status 130."""
    click.echo(f"interrupted (Ctrl-C): {text}", err=True)
    raise SystemExit(EXIT_INTERRUPTED)
