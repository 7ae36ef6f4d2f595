"""The product never runs the renderer's camera model: dotcal._render (the tests' oracle)
is imported by sim.py alone, and the host's camera work - the flashed table and pose, the
drift check, the exports, the report, the uncertainty - runs without it ever loading."""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

from dotcal import _native

PACKAGE = Path(__file__).resolve().parents[2] / "host" / "dotcal"
#: the simulator of tests and benchmarks
ALLOWED = {"sim.py"}


def _imports_render(tree: ast.AST) -> bool:
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and "_render" in node.module:
            return True
        if isinstance(node, ast.ImportFrom) and any(a.name == "_render" for a in node.names):
            return True
        if isinstance(node, ast.Import) and any("_render" in a.name for a in node.names):
            return True
    return False


def test_only_the_simulator_imports_the_renderer() -> None:
    found = {
        str(p.relative_to(PACKAGE))
        for p in PACKAGE.rglob("*.py")
        if _imports_render(ast.parse(p.read_text(), str(p)))
    }
    assert found == ALLOWED


def test_the_native_module_holds_no_renderer() -> None:
    own = vars(_native)
    for name in (
        "render_board",
        "project_points",
        "undistort_points",
        "ideal_contour_centres",
    ):
        assert name not in own, name
    assert "camera_project" in own and "board_pose" in own


def test_the_products_camera_work_never_loads_the_renderer(tmp_path: Path) -> None:
    script = textwrap.dedent(
        """
        import sys
        import numpy as np
        import dotcal.cli, dotcal.cmd_verify, dotcal.export, dotcal.flash, dotcal.live_calibrate
        import dotcal.modeldiff, dotcal.report, dotcal.uncertainty
        from dotcal.camera import Camera

        cam = Camera(1280, 960, 1050.0, 1048.0, 652.3, 487.9, 0.0, (-0.3, 0.12, 0.0008, -0.0005, -0.025))
        d = cam.as_dict()
        rows, cols = np.meshgrid(np.arange(7), np.arange(9), indexing="ij")
        board = np.column_stack([cols.ravel() * 30.0, rows.ravel() * 30.0, np.zeros(63)])
        tilt = np.array([[1, 0, 0], [0, 0.9, -0.43589], [0, 0.43589, 0.9]])
        uv = cam.project(board @ tilt.T + [-120, -90, 600])
        dots = {"row": rows.ravel() * 1.0, "col": cols.ravel() * 1.0, "u": uv[:, 0], "v": uv[:, 1]}
        dotcal.flash.calibration_record(d, "S1", 1, pose=dotcal.flash.plane_pose(d, "dots:9x7:30:d16", dots))
        dotcal.cmd_verify.view_errors(d, "dots:9x7:30:d16", dots)
        dotcal.export.export_text({"camera": d}, "ros")
        dotcal.report.distortion_field(d)
        dotcal.uncertainty.model_uncertainty(d, ["fx", "k1"], np.eye(2) * 1e-6)
        dotcal.modeldiff.model_difference(d, d)
        print("renderer loaded" if "dotcal._render" in sys.modules else "renderer not loaded")
        """
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "renderer not loaded"
