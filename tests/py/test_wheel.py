"""The host tool installs like any Python tool: the wheel that `make wheel`
writes into build/dist/ holds the native module and no test data, and once
installed into a fresh virtual environment, outside the source tree, it runs
`dotcal --version` and `dotcal detect` on a vendored photograph, and `dotcal ui`
serves its page and script from the installed package."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import urllib.request
import venv
import zipfile
from pathlib import Path

import pytest

from real_data import RCT_FILES, RCT_SPEC, require

ROOT = Path(__file__).resolve().parents[2]
DIST = ROOT / "build" / "dist"


def _wheel() -> Path:
    wheels = sorted(DIST.glob("dotcal-*.whl"))
    assert len(wheels) == 1, f"expected one wheel in {DIST}, found {wheels}: run `make wheel`"
    return wheels[0]


def test_wheel_holds_the_native_module_and_no_test_data() -> None:
    names = zipfile.ZipFile(_wheel()).namelist()
    assert any(n.startswith("dotcal/_native") and n.endswith(".so") for n in names)
    # the ground-truth renderer (the tests' oracle) stays out of the product
    assert not any(n.startswith("dotcal/_render") for n in names), names
    source = {str(p.relative_to(ROOT / "host")) for p in (ROOT / "host" / "dotcal").rglob("*.py")}
    assert source <= set(names), sorted(source - set(names))
    # the browser station's page is served from the package (it must work with no internet)
    static = {
        str(p.relative_to(ROOT / "host")) for p in (ROOT / "host" / "dotcal" / "ui" / "static").iterdir()
    }
    assert static and static <= set(names), sorted(static - set(names))
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    data = [n for n in names if n.startswith("tests/") or n.endswith((".png", ".jpg", ".bin", ".pgm"))]
    assert data == []


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv (no access to the source tree or .venv) with the wheel installed."""
    home = tmp_path_factory.mktemp("wheel-user")
    env_dir = home / "venv"
    venv.EnvBuilder(with_pip=True, clear=True).create(env_dir)
    pip = subprocess.run(
        [
            str(env_dir / "bin" / "python"),
            "-m",
            "pip",
            "install",
            "--quiet",
            str(_wheel()),
        ],
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert pip.returncode == 0, pip.stderr
    return env_dir


def _run(env_dir: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = f"{env_dir / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    return subprocess.run(
        list(args),
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_installed_wheel_reports_its_versions(installed: Path, tmp_path: Path) -> None:
    done = _run(installed, tmp_path, str(installed / "bin" / "dotcal"), "--version")
    assert done.returncode == 0, done.stderr
    words = done.stdout.split()
    assert words[0] == "dotcal" and words[1][0].isdigit()
    assert "wire protocol" in done.stdout and "calibration record" in done.stdout
    where = _run(
        installed,
        tmp_path,
        str(installed / "bin" / "python"),
        "-c",
        "import dotcal, dotcal._native; print(dotcal.__file__); print(dotcal._native.__file__)",
    )
    assert where.returncode == 0, where.stderr
    for line in where.stdout.split():
        assert Path(line).resolve().is_relative_to(installed.resolve()), line
        assert not Path(line).resolve().is_relative_to(ROOT), line


def test_installed_wheel_detects_a_vendored_photo(installed: Path, tmp_path: Path) -> None:
    photo = tmp_path / "view.png"
    shutil.copy(require(RCT_FILES[:1])[0], photo)
    done = _run(
        installed,
        tmp_path,
        str(installed / "bin" / "dotcal"),
        "detect",
        "--target",
        RCT_SPEC,
        "--json",
        photo.name,
    )
    assert done.returncode == 0, done.stderr
    image = json.loads(done.stdout)["images"][0]
    assert image["found"] is True
    assert len(image["dots"]) == 100
    assert sys.executable not in done.stdout


def test_installed_wheel_serves_the_station_page(installed: Path, tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    args = [
        str(installed / "bin" / "dotcal"),
        "ui",
        "--port",
        str(tmp_path / "none"),
        "--target",
        "dots:9x7:20",
    ]
    proc = subprocess.Popen(
        [*args, "--no-browser", "--http-port", "0", "--db", str(tmp_path / "log.db")],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert line.startswith("dotcal ui: http://127.0.0.1:"), (line, proc.stderr and proc.stderr.read())
        base = line.split()[2].rstrip("/")
        for path, needle in (
            ("/", "dotcal-csrf"),
            ("/static/station.js", "WebSocket"),
            ("/static/station.css", "panel"),
        ):
            with urllib.request.urlopen(base + path, timeout=30) as answer:
                assert answer.status == 200 and needle in answer.read().decode(), path
    finally:
        proc.terminate()
        proc.wait(timeout=30)
