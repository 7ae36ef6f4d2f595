"""Digests of the detector's output, to show that a refactor of firmware/vision
changes nothing it reports.

Runs dotcal._native.detect over rendered plain boards (bench-detect's poses),
the same poses on coded boards, close coded views that run off the frame
(test_detect_coded's corner rig and coded_rig's close views) and the real
photographs of tests/data/real, each with and without allow_partial, and
hashes every field of each result: status, reason, size, candidate count and
every dot's row, col, u, v, major, minor, angle, residual, contrast and edge
points (floats by their exact hex form). The arena figures are hashed apart
(a change in where scratch lives moves them and nothing else).

  detect_digest.py --out before.json            record
  detect_digest.py --out after.json --against before.json   compare (exit 1 on a difference)

Images are rendered once into --cache (an .npz per view), so a second run on
another build compares the same pixels without rendering again.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py"))

import coded_rig
import test_detect_coded as corner
from bench_detect import REAL, REAL_SETS, coded_spec
from detect_views import make_views, render, render_pose
from dotcal import _native
from dotcal.images import load_grey

RESULT_FIELDS = ("found", "status", "reason", "width", "height", "candidate_count")
DOT_FIELDS = (
    "row",
    "col",
    "u",
    "v",
    "major",
    "minor",
    "angle_deg",
    "residual",
    "contrast",
    "edge_points",
    "polarity",
    "clipped",
)


def _exact(value: object) -> str:
    return value.hex() if isinstance(value, float) else repr(value)


def detection_text(res: dict) -> str:
    parts = [f"{k}={_exact(res[k])}" for k in RESULT_FIELDS]
    for d in res["dots"]:
        missing = set(d) - set(DOT_FIELDS)
        if missing:
            raise KeyError(f"dot fields not hashed: {sorted(missing)}")
        parts.append(",".join(_exact(d.get(k)) for k in DOT_FIELDS))
    return "\n".join(parts)


def views(cache: Path) -> Iterator[tuple[str, str, np.ndarray]]:
    """(name, spec, image) of every view, rendered into cache on first use."""

    def cached(name: str, make) -> np.ndarray:
        path = cache / f"{name}.npz"
        if path.is_file():
            return np.load(path)["image"]
        image = make()
        np.savez_compressed(path, image=image)
        return image

    for width, height, seed, count in ((1280, 960, 2024, 20), (2592, 1944, 77, 8)):
        for i, v in enumerate(make_views(width, height, count, seed)):
            yield f"plain-{width}-{i}", v.target, cached(f"plain-{width}-{i}", lambda v=v: render(v)[0])
            cspec = coded_spec(v.target)
            if cspec is None:
                continue
            name = f"coded-whole-{width}-{i}"
            image = cached(name, lambda v=v, s=cspec: render_pose(v.camera, s, v.rvec, v.tvec, v.seed)[0])
            yield name, cspec, image
    for i, v in enumerate(corner.corner_views(20, 2024)):
        name = f"coded-corner-{i}"
        yield name, corner.SPEC, cached(name, lambda v=v: corner.render_view(v)[0])
    for seed in (3, 7):
        for i, v in enumerate(coded_rig.views(seed)):
            name = f"coded-rig{seed}-{i}"
            yield name, coded_rig.TARGET, cached(name, lambda v=v: coded_rig.render(v).image)
    for folder, pattern, spec in REAL_SETS:
        for path in sorted((REAL / folder).glob(pattern)):
            yield f"real-{folder}-{path.stem}", spec, load_grey(path)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--against", type=Path)
    ap.add_argument("--cache", type=Path, default=Path("build/detect-digest-cache"))
    args = ap.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    digests: dict[str, dict[str, str]] = {}
    for name, spec, image in views(args.cache):
        for partial in (False, True):
            res = _native.detect(image, spec, allow_partial=partial)
            memory = f"{res['arena_peak']} {res['arena_bytes']}"
            digests[f"{name}{'-partial' if partial else ''}"] = {
                "detection": hashlib.sha256(detection_text(res).encode()).hexdigest(),
                "memory": memory,
                "status": res["status"],
                "dots": str(len(res["dots"])),
            }
    everything = hashlib.sha256(
        "".join(k + v["detection"] for k, v in sorted(digests.items())).encode()
    ).hexdigest()
    statuses: dict[str, int] = {}
    for v in digests.values():
        statuses[v["status"]] = statuses.get(v["status"], 0) + 1
    args.out.write_text(json.dumps({"all": everything, "views": digests}, indent=1, sort_keys=True))
    print(f"{len(digests)} detections {statuses}: sha256 of all {everything}")
    if args.against is None:
        return 0
    old = json.loads(args.against.read_text())
    differ = [k for k in digests if old["views"].get(k, {}).get("detection") != digests[k]["detection"]]
    missing = sorted(set(old["views"]) - set(digests))
    moved = [k for k in digests if k in old["views"] and old["views"][k]["memory"] != digests[k]["memory"]]
    print(f"against {args.against}: {len(differ)} differ, {len(missing)} missing; its all {old['all']}")
    for k in differ[:20]:
        print("  differs:", k)
    print(f"arena figures (peak, bytes) moved in {len(moved)} of {len(digests)}")
    for k in moved[:5]:
        print(f"  {k}: {old['views'][k]['memory']} -> {digests[k]['memory']}")
    return 1 if differ or missing else 0


if __name__ == "__main__":
    sys.exit(main())
