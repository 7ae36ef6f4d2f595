"""Generate the pixel-locking correction tables of firmware/vision/subpixel_unlock.c.

dc_subpixel_edge fits a parabola to log |g| at three samples along canny's
direction bucket. Across a straight edge |g| is close to, but not exactly,
a Gaussian, so the parabola's vertex t is off the true edge offset p by a
small odd, periodic function of p (pixel locking), whose size depends on the
edge's width. This script models the edge as a step, integrated over the
pixel's footprint and blurred by a Gaussian PSF of sigma in [0, 3] px, runs
the detector's own kernels and three-sample fit on it, and tabulates the
correction p - t against the measured offset t and the measured bend
(dc_edge_point.bend), the two quantities the firmware has at hand.

Two edge geometries, exact for the parts of a dot whose phase is coherent:
- axis: the edge runs along a pixel axis, the step is (1, 0) or (0, 1).
  Pixels then sample the profile at 1 px along the normal with a 1 px box
  footprint, and the gradient is the derivative kernel alone (the smoothing
  across the step sums a constant).
- diag: the edge runs at 45 deg, the step is (1, 1) or (-1, 1). The pixel
  values depend on x + y only: a lattice of 1/sqrt(2) px along the normal,
  with a triangular footprint (the projected square) of half-width
  1/sqrt(2); both gradient components are the derivative kernel convolved
  with the smoothing kernel along that lattice, and the samples lie two
  lattice steps apart.
Each is built for the 9-tap kernels (steps of 1 and of 2, DC_SUBPIXEL_WIDE
and DC_SUBPIXEL_FAR) and the 5-tap ones (DC_SUBPIXEL_NARROW).

Tables: rows are the bend, -bend = 0, 0.25, .. (Q16 units of
log2 |g|^2 per step^2), columns are |t| = 0, 1/32, .. 1/2 step; entries the
correction in Q16 step units for t >= 0 (odd in t). Bends outside the
modelled range take the nearest modelled edge width.

Run: .venv/bin/python tests/bench/gen_subpixel_bias.py  (prints C).
"""

from __future__ import annotations

import math

import numpy as np

SMOOTH9 = np.array([1, 8, 28, 56, 70, 56, 28, 8, 1], float)
DERIV9 = np.array([-1, -6, -14, -14, 0, 14, 14, 6, 1], float)
SMOOTH5 = np.array([1, 4, 6, 4, 1], float)
DERIV5 = np.array([-1, -2, 0, 2, 1], float)

T_NODES = 17  # |t| = 0 .. 1/2 in steps of 1/32
SIGMAS = np.linspace(0.0, 3.0, 121)
PHASES = np.linspace(0.0, 0.5, 101)

_erf = np.frompyfunc(math.erf, 1, 1)


def _cum2(y: np.ndarray, sigma: float) -> np.ndarray:
    """H(y) = double integral of the blurred step: H'' = Phi(y / sigma)."""
    if sigma == 0.0:
        return np.where(y > 0, y * y / 2, 0.0)
    z = y / sigma
    cdf = 0.5 * (1.0 + _erf(z / math.sqrt(2.0)).astype(float))
    pdf = np.exp(-z * z / 2) / math.sqrt(2 * math.pi)
    return (y * y + sigma * sigma) / 2 * cdf + y * sigma / 2 * pdf


def _cum1(y: np.ndarray, sigma: float) -> np.ndarray:
    """G(y) = integral of the blurred step: G' = Phi(y / sigma)."""
    if sigma == 0.0:
        return np.maximum(y, 0.0)
    z = y / sigma
    cdf = 0.5 * (1.0 + _erf(z / math.sqrt(2.0)).astype(float))
    pdf = np.exp(-z * z / 2) / math.sqrt(2 * math.pi)
    return y * cdf + sigma * pdf


def edge_profile(x: np.ndarray, sigma: float, diag: bool) -> np.ndarray:
    """Step at 0 blurred by sigma and averaged over the pixel footprint along the normal."""
    if diag:  # triangle of half-width w = 1/sqrt(2): two boxes w wide
        w = 1.0 / math.sqrt(2.0)
        return (_cum2(x + w, sigma) - 2 * _cum2(x, sigma) + _cum2(x - w, sigma)) / (w * w)
    return _cum1(x + 0.5, sigma) - _cum1(x - 0.5, sigma)


def fit(g: np.ndarray, centre: int, m: int) -> tuple[float, float]:
    lb, lh, la = (math.log2(float(g[centre + k * m]) ** 2) for k in (-1, 0, 1))
    curv = lb - 2 * lh + la
    return (lb - la) / (2 * curv), curv


def model(kind: str, diag: bool, reach: int) -> list[tuple[float, float, float]]:
    """(measured t, measured bend, true p) over the modelled edge widths and phases."""
    smooth, deriv = (SMOOTH9, DERIV9) if kind == "wide" else (SMOOTH5, DERIV5)
    filt = np.convolve(deriv, smooth) if diag else deriv
    h = 1.0 / math.sqrt(2.0) if diag else 1.0  # lattice spacing along the normal, px
    m = 2 * reach if diag else reach  # lattice points per step
    half = 24
    idx = np.arange(-half, half + 1)
    out = []
    for sigma in SIGMAS:
        for p in PHASES:
            edge = p * m * h  # the edge, p steps from the centre sample
            f = edge_profile(idx * h - edge, float(sigma), diag)
            g = np.abs(np.convolve(f, filt, "same"))
            t, bend = fit(g, half, m)
            out.append((t, bend, p))
    return out


def table(kind: str, diag: bool, reach: int, bend_shift: int, sigma_max: float) -> tuple[int, np.ndarray]:
    """First row's -bend (in rows of 2^bend_shift Q16) and the rows of corrections, from the
    edge of sigma_max (wider edges share the first row) to the sharpest."""
    rows = model(kind, diag, reach)
    per_sigma = np.array(rows).reshape(len(SIGMAS), len(PHASES), 3)
    t_nodes = np.arange(T_NODES) / 32.0
    # for each width: the correction and the bend at the table's t nodes
    corr = np.empty((len(SIGMAS), T_NODES))
    bend = np.empty((len(SIGMAS), T_NODES))
    for i in range(len(SIGMAS)):
        t, b, p = per_sigma[i].T
        order = np.argsort(t)
        corr[i] = np.interp(t_nodes, t[order], (p - t)[order])
        bend[i] = np.interp(t_nodes, t[order], b[order])
    step = 2.0**bend_shift / 65536
    widest = int(np.searchsorted(SIGMAS, sigma_max))
    first = math.floor(-bend[: widest + 1].max() / step)
    last = math.ceil(-bend.min() / step)
    nodes = np.arange(first, last + 1) * step
    out = np.zeros((len(nodes), T_NODES))
    for j in range(T_NODES):
        # from the widest edge down; stop where -bend stops growing (sigma
        # near 0, where the phase moves the bend more than the width does)
        keep = [len(SIGMAS) - 1]
        for i in range(len(SIGMAS) - 2, -1, -1):
            if -bend[i, j] <= -bend[keep[-1], j]:
                break
            keep.append(i)
        out[:, j] = np.interp(nodes, -bend[keep, j], corr[keep, j])  # clamps outside
    out[:, 0] = 0.0
    return first, out


def c_table(name: str, tab: np.ndarray) -> str:
    q = np.round(tab * 65536).astype(int)
    lines = [f"static const int16_t {name}[{len(tab)}][{T_NODES}] = {{"]
    for row in q:
        lines.append("    {" + ", ".join(str(v) for v in row) + "},")
    lines.append("};")
    return "\n".join(lines)


# (kernels, reach, name, diagonal, row step 2^shift Q16 of bend, widest edge modelled px):
# rows fine where the correction changes fast (axis steps on sharp edges:
# sigma 0 .. 0.3 px moves the bend by only ~0.05), coarse elsewhere.
TABLES = (
    ("wide", 1, "wide", False, 9, 1.6),
    ("wide", 1, "wide", True, 11, 2.0),
    ("wide", 2, "far", False, 13, 3.0),
    ("wide", 2, "far", True, 13, 3.0),
    ("narrow", 1, "narrow", False, 11, 1.6),
    ("narrow", 1, "narrow", True, 12, 2.0),
)


def main() -> None:
    for kind, reach, label, diag, shift, sigma_max in TABLES:
        name = f"bias_{label}_{'diag' if diag else 'axis'}"
        first, tab = table(kind, diag, reach, shift, sigma_max)
        print(c_table(name, tab))
        print(f"/* {name}: first row at -bend = {first} << {shift} (Q16), {len(tab)} rows */")
        print()


if __name__ == "__main__":
    main()
