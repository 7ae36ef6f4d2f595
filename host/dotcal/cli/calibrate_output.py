"""What `dotcal calibrate` prints: the summary tables, the seed paper's per-dot
table, each camera's verdict and flash, and the several-camera table."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

DOT_COLUMNS = ("file", "row", "col", "radius px", "radius mm", "u px", "v px", "X mm", "Y mm", "residual px")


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
    if result.get("cross_validation"):
        print_cross_validation(console, result["cross_validation"])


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


def print_cross_validation(console: Console, cv: dict[str, Any]) -> None:
    """The halves of each split against both predictions, and the verdict."""
    t = Table(title="cross-validation: two disjoint halves of the views (rotation removed, px)")
    for col in ("split", "views", "fx", "diff RMS", "noise says", "ratio", "reported", "ratio"):
        t.add_column(col, justify="right", no_wrap=True)

    def num(x: Any, digits: int = 4) -> str:
        return "-" if x is None else f"{x:.{digits}f}"

    for r in cv["splits"]:
        t.add_row(
            r["split"],
            f"{r['views'][0]} + {r['views'][1]}",
            f"{r['fx'][0]:.1f} / {r['fx'][1]:.1f}",
            num(r["difference_rms_rotation_compensated_px"]),
            num(r["predicted_independent_px"]),
            num(r["ratio"], 2),
            num(r["predicted_reported_px"]),
            num(r["ratio_reported"], 2),
        )
    t.add_row("median", "", "", "", "", num(cv["ratio"], 2), "", num(cv["ratio_reported"], 2))
    t.add_row("pooled", "", "", "", "", num(cv["pooled_ratio"], 2), "", num(cv["pooled_ratio_reported"], 2))
    console.print(t)
    colour = "green" if cv["cause"] is None else "yellow"
    console.print(f"[{colour}]cross-validation:[/{colour}] {cv['verdict']}")


def print_outcome(console: Console, result: dict[str, Any], report_dir: str | None) -> None:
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


def print_several(console: Console, results: list[dict[str, Any]]) -> None:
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
