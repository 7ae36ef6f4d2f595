"""Cramér-Rao lower bound on each dot's image-centre position, from the renderer's own images.

The renderer's noise-free image of a view, I, is what render_board draws
before noise and rounding (`_render.render_board_float`: the board's radiance
blurred by the optics, integrated over each pixel, times the view's smooth
illumination); the noise is additive Gaussian, sigma grey levels. Translating
one dot's image content by
(du, dv) changes the expected pixels by g = (dI/du, dI/dv), so the Fisher
information of its centre is F = sum over its pixels of g g^T / sigma^2, and
any unbiased estimator of the centre has covariance >= F^-1.

dI/du comes from rendering with the camera's cx (cy) shifted by +-h: a
principal-point shift translates the whole board image (the light stays put,
as it does when a dot moves), so (I(cx + h) - I(cx - h)) / 2h is dI/du for
every dot at once.
Pixels are attributed to the dot whose truth contour centre is nearest, inside
its truth ellipse grown by half its semi-minor axis (at least 5 px, i.e. ~6 blur
sigmas beyond the rim; neighbours and the board edge are further away).

The bound treats everything but the centre (radius, shape, contrast, blur,
light) as known, and ignores the 8-bit rounding (which only removes
information), so it is a true lower bound for any unbiased detector; counting
the rounding as uniform noise (sigma^2 + 1/12) would raise it by 1 %.

`model_error_at_crb` feeds the solver the truth contour centres plus Gaussian
noise drawn from each dot's F^-1: the model error the best unbiased detector
would leave on these views.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

import sim
from dotcal import _native, _render
from dotcal.calibration.uncertainty import model_uncertainty
from dotcal.camera import model_difference


def noise_free_image(
    cam: dict[str, Any],
    target: str,
    pose: sim.Pose,
    *,
    blur_sigma: float = sim.DEFAULT_BLUR,
    light: float = sim.DEFAULT_LIGHT,
    seed: int = 1,
    supersample: int = 8,
) -> np.ndarray:
    """What render_board draws before noise and rounding, as floats."""
    return np.asarray(
        _render.render_board_float(
            cam,
            target,
            pose.rvec,
            pose.tvec,
            blur=blur_sigma,
            light=light,
            seed=seed,
            supersample=supersample,
        ),
        dtype=float,
    )


@dataclass
class ViewCrb:
    truth: dict[str, np.ndarray]  # the renderer's truth of the visible dots
    fisher: np.ndarray  # N x 2 x 2, per dot, 1/px^2
    covariance: np.ndarray  # N x 2 x 2, F^-1, px^2
    pixels: np.ndarray  # N, pixels attributed to each dot


def rig_crb(
    rig: sim.Rig,
    *,
    noise: float = sim.DEFAULT_NOISE,
    blur_sigma: float = sim.DEFAULT_BLUR,
    light: float = sim.DEFAULT_LIGHT,
    seeds: list[int] | None = None,
    step: float = 0.05,
    supersample: int = 8,
) -> list[ViewCrb]:
    """Per-dot CRB of every view of a rig, as sim.render_rig renders it (view k with seed k + 1).

    step: the principal-point shift, px (0.05 agrees with 0.025 to 0.05 %);
    supersample: the radiance's (8 and 32 agree to 1e-5).
    """
    cam = rig.camera.to_dict()
    w, h = cam["width"], cam["height"]
    seeds = seeds if seeds is not None else [k + 1 for k in range(len(rig.poses))]
    kr = math.ceil(4.0 * blur_sigma) + 1  # the blur's reach beyond the rim, px
    truths, windows, masks = [], [], []
    for pose in rig.poses:
        t = _render.ideal_contour_centres(cam, rig.target, pose.rvec, pose.tvec)
        ok = t["visible"]
        truth = {key: np.asarray(val)[ok] for key, val in t.items()}
        centres = np.stack([truth["u_contour"], truth["v_contour"]], axis=1)
        a, b = truth["major"] / 2.0, truth["minor"] / 2.0
        grow = np.maximum(0.5 * b, 5.0)
        reach = a + grow
        view_windows, view_masks = [], []
        for d in range(len(centres)):
            u0 = max(0, math.floor(centres[d, 0] - reach[d]) - kr - 1)
            u1 = min(w, math.ceil(centres[d, 0] + reach[d]) + kr + 2)
            v0 = max(0, math.floor(centres[d, 1] - reach[d]) - kr - 1)
            v1 = min(h, math.ceil(centres[d, 1] + reach[d]) + kr + 2)
            uu, vv = np.meshgrid(np.arange(u0, u1, dtype=float), np.arange(v0, v1, dtype=float))
            # inside the grown ellipse, and nearer this dot than any other
            ang = math.radians(truth["angle_deg"][d])
            du, dv = uu - centres[d, 0], vv - centres[d, 1]
            x = du * math.cos(ang) + dv * math.sin(ang)
            y = -du * math.sin(ang) + dv * math.cos(ang)
            mask = (x / (a[d] + grow[d])) ** 2 + (y / (b[d] + grow[d])) ** 2 <= 1.0
            near = np.hypot(*(centres - centres[d]).T) < reach + reach[d]
            for o in np.flatnonzero(near):
                if o != d:
                    mask &= du**2 + dv**2 <= (uu - centres[o, 0]) ** 2 + (vv - centres[o, 1]) ** 2
            view_windows.append((u0, u1, v0, v1))
            view_masks.append(mask)
        truths.append(truth)
        windows.append(view_windows)
        masks.append(view_masks)
    # dI/du and dI/dv by central differences of principal-point shifts, kept per dot window. The
    # loop over the shifted cameras is outermost: the native renderer caches three cameras.
    grads: list[list[dict[str, np.ndarray]]] = [[{} for _ in v] for v in windows]
    for key in ("cx", "cy"):
        for sign in (1.0, -1.0):
            shifted = cam | {key: cam[key] + sign * step}
            for k, pose in enumerate(rig.poses):
                image = noise_free_image(
                    shifted,
                    rig.target,
                    pose,
                    blur_sigma=blur_sigma,
                    light=light,
                    seed=seeds[k],
                    supersample=supersample,
                )
                for d, (u0, u1, v0, v1) in enumerate(windows[k]):
                    part = image[v0:v1, u0:u1] * (sign / (2.0 * step))
                    grads[k][d][key] = grads[k][d].get(key, 0.0) + part
    out = []
    for k in range(len(rig.poses)):
        n = len(windows[k])
        fisher = np.zeros((n, 2, 2))
        pixels = np.zeros(n, dtype=int)
        for d in range(n):
            mask = masks[k][d]
            gu = grads[k][d]["cx"][mask]
            gv = grads[k][d]["cy"][mask]
            fisher[d] = np.array([[gu @ gu, gu @ gv], [gu @ gv, gv @ gv]]) / noise**2
            pixels[d] = int(mask.sum())
        out.append(ViewCrb(truths[k], fisher, np.linalg.inv(fisher), pixels))
    return out


def crb_sd(crbs: list[ViewCrb]) -> np.ndarray:
    """sqrt(trace(F^-1)) of every dot: the bound on its centre's RMS position error, px."""
    return np.concatenate([np.sqrt(np.trace(c.covariance, axis1=1, axis2=2)) for c in crbs])


def detector_errors(rig: sim.Rig, detections: list[dict[str, Any]]) -> np.ndarray:
    """Distance of each detected dot's centre from the renderer's truth contour centre, px."""
    return np.array([float(np.hypot(*e)) for e in sim.detector_offsets(rig, detections).values()])


def detector_noise_errors(
    rig: sim.Rig, noisy: list[dict[str, Any]], clean: list[dict[str, Any]]
) -> np.ndarray:
    """Distance between each dot's centre detected on the noisy render and on the noise-free one, px:
    the part of the detector's error the noise causes (the noise-free error is its bias)."""
    a, b = sim.detector_offsets(rig, noisy), sim.detector_offsets(rig, clean)
    return np.array([float(np.hypot(*(a[key] - b[key]))) for key in a if key in b])


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def crb_views(
    crbs: list[ViewCrb],
    rng: np.random.Generator,
    *,
    weighted: bool = False,
    scale: float = 1.0,
) -> list[dict]:
    """Solver views: the truth contour centres and ellipses, the centres moved by draws of
    N(0, F^-1) times scale; weighted adds each dot's weight 1 / trace(F^-1)."""
    views = []
    for c in crbs:
        chol = np.linalg.cholesky(c.covariance)
        noise = scale * np.einsum("nij,nj->ni", chol, rng.standard_normal((len(c.covariance), 2)))
        view = {
            "row": c.truth["row"].astype(float),
            "col": c.truth["col"].astype(float),
            "u": c.truth["u_contour"] + noise[:, 0],
            "v": c.truth["v_contour"] + noise[:, 1],
            "major": c.truth["major"].astype(float),
            "minor": c.truth["minor"].astype(float),
        }
        if weighted:
            view["weight"] = 1.0 / np.trace(c.covariance, axis1=1, axis2=2)
        views.append(view)
    return views


def model_error_at_crb(
    rig: sim.Rig,
    crbs: list[ViewCrb],
    draws: int = 8,
    seed: int = 0,
    *,
    weighted: bool = False,
) -> np.ndarray:
    """draws x 3, px: plain and rotation-compensated model RMS error of bias-corrected solves on
    CRB noise, and the plain RMS error the solve's covariance predicts (dotcal.calibration.uncertainty)."""
    cam = rig.camera.to_dict()
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(draws):
        r = _native.calibrate(
            crb_views(crbs, rng, weighted=weighted),
            rig.target,
            cam["width"],
            cam["height"],
            bias_correction=True,
        )
        m = model_difference(cam, r["camera"])
        e = model_uncertainty(r["camera"], r["free_parameters"], r["covariance"])
        out.append((m.rms_px, m.rms_rotation_compensated_px, e["rms"]))
    return np.array(out)


def disc_crb_sd(radius_px: float, contrast: float, blur_sigma: float, noise: float) -> float:
    """Closed form for a frontal disc, sqrt(trace(F^-1)) px.

    The rim's profile is a step of height C smoothed by the blur and the pixel
    footprint, ~ a Gaussian edge of s^2 = blur^2 + 1/12. Along the rim at angle t
    dI/du = C cos(t) phi_s(d), so F_uu = (C / sigma)^2 * pi R * int phi_s^2 =
    (C / sigma)^2 * sqrt(pi) R / (2 s), the same for v, no cross term:
    sqrt(trace(F^-1)) = sigma * 2 sqrt(s / (sqrt(pi) R)) / C.
    """
    s = math.sqrt(blur_sigma**2 + 1.0 / 12.0)
    f = (contrast / noise) ** 2 * math.sqrt(math.pi) * radius_px / (2.0 * s)
    return math.sqrt(2.0 / f)
