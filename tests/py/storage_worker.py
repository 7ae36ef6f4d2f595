"""One station process for the storage tests: opens the log at LOCATION, says
`ready`, waits for `go` on stdin, then logs COUNT calibrations of station
STATION, each with the record it flashed (one transaction per pair). With
--pause-at N it says `paused` after N of them and waits for `go` again. At
the end it prints one JSON line: the run keys it made and whether it still
reached the server."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from typing import Any

from dotcal.calibration.accept import Verdict
from dotcal.device import protocol
from dotcal.storage import new_run_uuid, open_store
from dotcal.storage.common import calibration_row, flash_row
from record_synth import calib_record


def station_record(station: str, i: int) -> bytes:
    """The record calibration i of a station flashes: the same bytes for the test that checks them."""
    digits = sum(ord(c) for c in station)
    return calib_record(f"{station}-CAM-{i % 5}", i + 1, fx=700.0 + i * 0.125 + digits * 1e-3)


def station_result(station: str, i: int) -> dict[str, Any]:
    fields = protocol.decode_calib(station_record(station, i))
    camera = {k: fields[k] for k in ("model", "width", "height", "fx", "fy", "cx", "cy", "skew", "dist")}
    return {
        "camera": camera,
        "std": {"fx": 0.2},
        "rms_px": 0.05,
        "views": [{"used": True}] * 12,
    }


class Stations:
    """N station processes (this file) on one log, started together: each says
    `ready` once its store is open (migrations included), and none logs before
    all are ready."""

    def __init__(
        self,
        location: str,
        n: int,
        count: int,
        envs: list[dict[str, str]],
        pause_at: int | None = None,
    ):
        args = [location, "{station}", str(count)] + (
            [] if pause_at is None else ["--pause-at", str(pause_at)]
        )
        self.names = [f"st{k}" for k in range(n)]
        self.procs = [
            subprocess.Popen(
                [sys.executable, __file__, *(a.format(station=name) for a in args)],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                env=env,
            )
            for name, env in zip(self.names, envs, strict=True)
        ]

    def expect(self, word: str) -> None:
        """Waits until every station has said `word` (each one in turn: the order does not matter)."""
        for name, proc in zip(self.names, self.procs, strict=True):
            assert proc.stdout is not None
            line = proc.stdout.readline().strip()
            if line != word:
                proc.wait(timeout=60) if not line else None
                err = proc.stderr.read() if proc.poll() is not None and proc.stderr else ""
                raise AssertionError(f"station {name} said {line!r}, not {word!r}: {err}")

    def go(self) -> None:
        for proc in self.procs:
            assert proc.stdin is not None
            proc.stdin.write("go\n")
            proc.stdin.flush()

    def finish(self) -> list[tuple[dict[str, Any], str]]:
        """(the station's JSON line, its stderr) of each, once all have exited."""
        out = []
        for name, proc in zip(self.names, self.procs, strict=True):
            stdout, stderr = proc.communicate(timeout=600)
            assert proc.returncode == 0, f"station {name} failed ({proc.returncode}): {stderr}"
            out.append((json.loads(stdout.strip().splitlines()[-1]), stderr))
        return out

    def kill(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("location")
    ap.add_argument("station")
    ap.add_argument("count", type=int)
    ap.add_argument("--pause-at", type=int, default=None)
    args = ap.parse_args()
    store = open_store(args.location)
    print("ready", flush=True)
    sys.stdin.readline()
    keys = []
    for i in range(args.count):
        if i == args.pause_at:
            print("paused", flush=True)
            sys.stdin.readline()
        key = new_run_uuid()
        serial = f"{args.station}-CAM-{i % 5}"
        cal = calibration_row(
            station_result(args.station, i), serial=serial, station=args.station, verdict=Verdict(True, []),
            thresholds="rms<0.1", operator=f"op-{args.station}", run_uuid=key,
        )  # fmt: skip
        flash = flash_row(station_record(args.station, i), station=args.station, calibration_uuid=key)
        store.append([cal, flash])
        keys.append(key)
    online = getattr(store, "online", True)
    store.close()
    print(json.dumps({"keys": keys, "online": online}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
