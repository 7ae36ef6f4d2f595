"""The product never runs the renderer's camera model: dotcal._render (the tests' oracle)
is imported by no module of the package (the simulator, tests/py/sim.py, lives with the
tests), and the host's camera work - the flashed table and pose, the
drift check, the exports, the report, the uncertainty - runs without it ever loading."""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

from dotcal import _native

PACKAGE = Path(__file__).resolve().parents[2] / "host" / "dotcal"


def _imports_render(tree: ast.AST) -> bool:
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and "_render" in node.module:
            return True
        if isinstance(node, ast.ImportFrom) and any(a.name == "_render" for a in node.names):
            return True
        if isinstance(node, ast.Import) and any("_render" in a.name for a in node.names):
            return True
    return False


def test_no_module_of_the_package_imports_the_renderer() -> None:
    found = {
        str(p.relative_to(PACKAGE))
        for p in PACKAGE.rglob("*.py")
        if _imports_render(ast.parse(p.read_text(), str(p)))
    }
    assert len(list(PACKAGE.rglob("*.py"))) > 20
    assert found == set()
    assert _imports_render(ast.parse("from dotcal import _native, _render"))


def test_the_native_module_holds_no_renderer() -> None:
    own = vars(_native)
    for name in (
        "render_board",
        "project_points",
        "undistort_points",
        "ideal_contour_centres",
    ):
        assert name not in own, name
        assert not hasattr(_native, name), name
    assert "camera_project" in own and "board_pose" in own


def test_the_products_camera_work_never_loads_the_renderer(tmp_path: Path) -> None:
    script = textwrap.dedent(
        """
        import importlib, pkgutil, sys
        import numpy as np
        import dotcal
        for mod in pkgutil.walk_packages(dotcal.__path__, "dotcal."):
            if mod.name != "dotcal._render":
                importlib.import_module(mod.name)
        from dotcal.camera import Camera, model_difference
        from dotcal.calibration.uncertainty import model_uncertainty
        from dotcal.device.record import calibration_record, plane_pose
        from dotcal.live.verify import view_errors
        from dotcal.report.export import export_text
        from dotcal.report.html import distortion_field

        cam = Camera(1280, 960, 1050.0, 1048.0, 652.3, 487.9, 0.0, (-0.3, 0.12, 0.0008, -0.0005, -0.025))
        d = cam.as_dict()
        rows, cols = np.meshgrid(np.arange(7), np.arange(9), indexing="ij")
        board = np.column_stack([cols.ravel() * 30.0, rows.ravel() * 30.0, np.zeros(63)])
        tilt = np.array([[1, 0, 0], [0, 0.9, -0.43589], [0, 0.43589, 0.9]])
        uv = cam.project(board @ tilt.T + [-120, -90, 600])
        dots = {"row": rows.ravel() * 1.0, "col": cols.ravel() * 1.0, "u": uv[:, 0], "v": uv[:, 1]}
        calibration_record(d, "S1", 1, pose=plane_pose(d, "dots:9x7:30:d16", dots))
        view_errors(d, "dots:9x7:30:d16", dots)
        export_text({"camera": d}, "ros")
        distortion_field(d)
        model_uncertainty(d, ["fx", "k1"], np.eye(2) * 1e-6)
        model_difference(d, d)
        print("renderer loaded" if "dotcal._render" in sys.modules else "renderer not loaded")
        """
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "renderer not loaded"
