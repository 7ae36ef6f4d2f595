"""Does a calibration know what it does not know? Two calibrations from disjoint views
must differ by about what their own uncertainties predict (mrcal's cross-validation).

`compare` sets two results side by side: their projection difference over the image
(camera.model_difference, plain and rotation-compensated) against the difference
their reported uncertainties predict for two independent calibrations,
sqrt(u_a^2 + u_b^2).

`cross_validate` splits one set of views into two disjoint halves in four fixed ways
(alternate views, alternate pairs, first and second half, one fixed shuffle), solves
each half, and compares the halves (rotation-compensated RMS over the image) with two
predictions: the one independent detector noise gives (the covariance sigma^2
(J^T J)^-1 of each half), and the one each half reports (the larger of that and the
per-view noise model). One split's ratio rests on the few directions a model can err
in, and one ill-conditioned half can be far off: the figures are the medians over the
four splits, and the pooled ratios (RMS of the differences over RMS of the
predictions) are given too.

- ratio (against independent noise) near 1: the detector's noise explains the halves;
  far above 1: the noise model or the lens model is wrong.
- Which one: the whole set is also solved with a richer lens model (rational8). Three
  more coefficients lower the residuals of a lens the model already follows by a
  fraction of a percent; when they lower them by a fifth or more, the lens model is
  named. (Predicting each half's held-out views from the other half was tried first:
  a rational model fitted to half the views trades its coefficients against each
  other and predicts worse than the simple one even on a lens that needs it.)
  Otherwise the residuals are correlated within views, which the per-view noise
  model of the reported uncertainty accounts for (ratio_reported near 1 then).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from dotcal import _native
from dotcal.camera import model_difference
from dotcal.errors import CalibrationError

#: The four fixed splits; the shuffle's seed is part of the definition.
SPLITS = ("alternate", "pairs", "halves", "shuffle")
SHUFFLE_SEED = 2026
#: A half needs this many views for its own uncertainty to include the per-view noise model.
MIN_VIEWS: int = _native.MIN_VIEWS_FOR_VIEW_COVARIANCE
#: Median ratios: up to HONEST the uncertainty holds; above DISAGREE the halves disagree
#: beyond it; below PESSIMISTIC the halves agree better than their uncertainty says.
HONEST = 2.0
DISAGREE = 3.0
PESSIMISTIC = 0.5
#: A richer model whose residual RMS over all the views is lower by this factor names the lens model.
BETTER_FIT = 0.8

#: (indices of views, lens model) -> the result JSON of a solve of those views alone.
Solve = Callable[[Sequence[int], str], dict[str, Any]]


def split(n: int, name: str) -> tuple[list[int], list[int]]:
    """The two halves of views 0..n-1 under one of SPLITS."""
    idx = list(range(n))
    if name == "alternate":
        return idx[0::2], idx[1::2]
    if name == "pairs":
        return [i for i in idx if (i // 2) % 2 == 0], [i for i in idx if (i // 2) % 2 == 1]
    if name == "halves":
        return idx[: n // 2], idx[n // 2 :]
    if name == "shuffle":
        perm = [int(i) for i in np.random.default_rng(SHUFFLE_SEED).permutation(n)]
        return sorted(perm[: n // 2]), sorted(perm[n // 2 :])
    raise ValueError(f"unknown split {name!r}; choose from {', '.join(SPLITS)}")


def compare(a: dict[str, Any], b: dict[str, Any], step: int = 16) -> dict[str, Any]:
    """Two results (the `dotcal calibrate` JSON): their difference over A's image and the
    difference their reported uncertainties predict."""
    ca, cb = a["camera"], b["camera"]
    if (ca["width"], ca["height"]) != (cb["width"], cb["height"]):
        raise CalibrationError(
            f"the calibrations are of different image sizes ({ca['width']}x{ca['height']} and "
            f"{cb['width']}x{cb['height']}): nothing to compare"
        )
    d = model_difference(ca, cb, step)
    out: dict[str, Any] = {"difference_px": d.as_dict()}
    ua, ub = a.get("model_uncertainty_px") or {}, b.get("model_uncertainty_px") or {}
    predicted = {}
    for key in ("rms", "rms_rotation_compensated"):
        if ua.get(key) is not None and ub.get(key) is not None:
            predicted[key] = math.hypot(ua[key], ub[key])
    out["predicted_px"] = predicted
    if predicted.get("rms_rotation_compensated"):
        out["ratio"] = d.rms_rotation_compensated_px / predicted["rms_rotation_compensated"]
    if predicted.get("rms"):
        out["ratio_plain"] = d.rms_px / predicted["rms"]
    return out


def cross_validate(
    n_views: int, solve: Solve, model: str = "opencv5", full: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Solves the halves of the four splits of n_views views (solve: indices, model -> result)
    in the lens model given, and all of them in the richer one for the verdict, and judges them
    (module docstring). full: the solve of all n_views in `model` when the caller has it (the
    calibration being checked), so it is not solved again."""
    if n_views < 2 * MIN_VIEWS:
        raise CalibrationError(
            f"cross-validation needs at least {2 * MIN_VIEWS} views (two halves of {MIN_VIEWS}, "
            f"enough for each to estimate its own uncertainty); this set has {n_views}"
        )
    richer = "rational8" if model != "rational8" else None
    rows = []
    for name in SPLITS:
        first, second = split(n_views, name)
        ra, rb = solve(first, model), solve(second, model)
        c = compare(ra, rb)
        ia, ib = _independent(ra), _independent(rb)
        independent = math.hypot(ia, ib) if ia is not None and ib is not None else None
        diff = c["difference_px"]["rms_rotation_compensated_px"]
        rows.append(
            {
                "split": name,
                "views": [len(first), len(second)],
                "fx": [ra["camera"]["fx"], rb["camera"]["fx"]],
                "difference_rms_rotation_compensated_px": diff,
                "difference_max_rotation_compensated_px": c["difference_px"]["max_rotation_compensated_px"],
                "predicted_independent_px": independent,
                "predicted_reported_px": c["predicted_px"].get("rms_rotation_compensated"),
                "ratio": diff / independent if independent else None,
                "ratio_reported": c.get("ratio"),
            }
        )
    out: dict[str, Any] = {"splits": rows, "shuffle_seed": SHUFFLE_SEED, "model": model}
    for key, pred in (("ratio", "predicted_independent_px"), ("ratio_reported", "predicted_reported_px")):
        values = [r[key] for r in rows if r[key] is not None]
        out[key] = statistics.median(values) if len(values) == len(rows) else None
        preds = [r[pred] for r in rows]
        diff2 = sum(r["difference_rms_rotation_compensated_px"] ** 2 for r in rows)
        ok = all(p is not None and p > 0 for p in preds)
        out[f"pooled_{key}"] = math.sqrt(diff2 / sum(p**2 for p in preds)) if ok else None
    everything = list(range(n_views))
    out["residual_rms_px"] = {model: (full if full is not None else solve(everything, model))["rms_px"]}
    if richer:
        out["residual_rms_px"][richer] = solve(everything, richer)["rms_px"]
    out["verdict"], out["cause"] = _verdict(out, model, richer)
    return out


def cross_validate_into(result: dict[str, Any], n_views: int, solve: Solve, model: str = "opencv5") -> None:
    """result["cross_validation"] for the calibration `result` (the solve of all n_views), or a
    note saying why there is none: a check of the calibration never costs the calibration (a
    set too small to split, or a half the solver refuses)."""
    try:
        result["cross_validation"] = cross_validate(n_views, solve, model, full=result)
    except ValueError as exc:  # CalibrationError is one; the solver's own refusals are the rest
        result["notes"].append(f"no cross-validation: {exc}")


def _independent(result: dict[str, Any]) -> float | None:
    """The uncertainty (RMS, rotation removed) that independent noise alone would give."""
    return (
        (result.get("uncertainty") or {})
        .get("noise_model", {})
        .get("independent_rms_rotation_compensated_px")
    )


def _verdict(cv: dict[str, Any], model: str, richer: str | None) -> tuple[str, str | None]:
    ratio, reported = cv["ratio"], cv["ratio_reported"]
    if ratio is None or reported is None:
        return "the halves' uncertainty could not be computed", None
    fit = cv["residual_rms_px"]
    head = (
        f"the two halves differ by {ratio:.2f}x what independent detector noise predicts and by "
        f"{reported:.2f}x their reported uncertainty (medians of {len(cv['splits'])} splits)"
    )
    if richer is not None and fit[richer] < BETTER_FIT * fit[model]:
        return (
            f"{head}: the lens model cannot follow this lens: {richer} fits the views with "
            f"{fit[richer]:.4f} px RMS against {fit[model]:.4f} px for {model}; calibrate "
            f"with --model {richer}",
            "lens model",
        )
    if ratio <= HONEST:
        if ratio < PESSIMISTIC:
            return f"{head}: the halves agree better than predicted; the uncertainty is not optimistic", None
        return f"{head}: the detector noise explains the halves; the uncertainty is honest", None
    if reported <= HONEST:
        return (
            f"{head}: the residuals are correlated within views (a board that is not flat, blur, lighting); "
            "the reported uncertainty, with its per-view noise model, accounts for it",
            "noise model",
        )
    return (
        f"{head}: the views share an error that neither noise model sees (a board that is not flat, a lens "
        "the model cannot follow outside the data, or too few views in parts of the image); add views that "
        "fill the image and tilt the board more",
        "noise model",
    )
