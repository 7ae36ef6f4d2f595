"""The station key end to end against dotcam-emu: PROVISION_KEY through
`dotcal provision-key`, signed and unsigned WRITE_CALIB, re-keying, the key
surviving a restart, and the host's tags against HMAC spelled out from RFC
2104 (itself checked with RFC 4231's published values)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from dotcal.cli import main
from dotcal.device import flash, station_key
from dotcal.device.link import NakError, Session
from dotcal.device.protocol import Capability, MessageType, NakCode
from emu_util import TEST_SCENARIO, Emulator
from test_emu_store import record, stored_crc

KEY = bytes(range(1, 33))
OTHER = bytes(range(101, 133))


def provision(port: str, key_file: Path, *extra: str) -> tuple[int, str]:
    r = CliRunner().invoke(main, ["provision-key", "--port", port, "--key-file", str(key_file), *extra])
    return r.exit_code, r.output


def key_file(tmp: Path, name: str, key: bytes) -> Path:
    p = tmp / name
    p.write_text(key.hex() + "\n")
    return p


def stored(port: str) -> bytes:
    with Session(port) as s:
        return bytes(s.read_calib()["record"])


def rfc2104_hmac_sha256(key: bytes, message: bytes) -> bytes:
    """HMAC spelled out from its definition (RFC 2104) on SHA-256 alone: a
    reference that shares no code with the hmac module the host signs with."""
    block = 64
    if len(key) > block:
        key = hashlib.sha256(key).digest()
    key = key.ljust(block, b"\x00")
    inner = hashlib.sha256(bytes(b ^ 0x36 for b in key) + message).digest()
    return hashlib.sha256(bytes(b ^ 0x5C for b in key) + inner).digest()


#: RFC 4231 section 4: (key, data, HMAC-SHA-256), cases 1, 2, 3 and 6.
RFC_4231 = [
    (
        b"\x0b" * 20,
        b"Hi There",
        "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7",
    ),
    (
        b"Jefe",
        b"what do ya want for nothing?",
        "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843",
    ),
    (
        b"\xaa" * 20,
        b"\xdd" * 50,
        "773ea91e36800e46854db8ebd09181a72959098b3ef8c122d9635514ced565fe",
    ),
    (
        b"\xaa" * 131,
        b"Test Using Larger Than Block-Size Key - Hash Key First",
        "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54",
    ),
]


@pytest.mark.parametrize(("key", "data", "tag"), RFC_4231)
def test_the_reference_hmac_gives_the_rfc_4231_values(key: bytes, data: bytes, tag: str) -> None:
    assert rfc2104_hmac_sha256(key, data).hex() == tag


def test_tags_are_the_protocol_construction() -> None:
    # PROTOCOL.md 3.6: the label's ASCII bytes, then the whole record; for a
    # new key, the label, the key's length byte and the key
    for rec in (record(1), record(7, fx=712.5)):
        want = rfc2104_hmac_sha256(KEY, b"DCAL-WRITE-CALIB-v1" + rec)
        assert station_key.sign_record(KEY, rec) == want
    want = rfc2104_hmac_sha256(KEY, b"DCAL-PROVISION-KEY-v1" + bytes([32]) + OTHER)
    assert station_key.sign_new_key(KEY, OTHER) == want
    assert station_key.sign_record(OTHER, record(1)) != station_key.sign_record(KEY, record(1))


def test_without_a_key_writes_work_as_before(tmp_path: Path) -> None:
    with Emulator(tmp_path / "emu", tmp_path / "store") as emu, Session(emu.port) as s:
        assert not Capability(s.hello()["capabilities"]) & Capability.STATION_KEY
        assert s.write_calib(record(1)) == stored_crc(record(1))


def test_provisioned_key_gates_writes_and_survives_restart(tmp_path: Path) -> None:
    store = tmp_path / "store"
    right = key_file(tmp_path, "right.key", KEY)
    wrong = key_file(tmp_path, "wrong.key", OTHER)
    old = record(1)
    with Emulator(tmp_path / "a", store) as emu:
        with Session(emu.port) as s:
            s.write_calib(old)
        code, out = provision(emu.port, right)
        assert code == 0, out
        r = CliRunner().invoke(main, ["info", "--port", emu.port, "--json"])
        assert r.exit_code == 0 and "station_key" in json.loads(r.output)["capabilities"]
        assert KEY.hex() not in r.output
        with Session(emu.port) as s:
            info = s.hello()
            assert Capability(info["capabilities"]) & Capability.STATION_KEY
            new = record(2)
            for tag, why in (
                (b"", "needs its tag"),
                (station_key.sign_record(OTHER, new), "does not match"),
            ):
                with pytest.raises(NakError) as e:
                    s.write_calib(new, auth_tag=tag)
                assert e.value.code == NakCode.AUTH_FAILED and why in e.value.text
            # A tag for another record does not carry over.
            with pytest.raises(NakError) as e:
                s.write_calib(new, auth_tag=station_key.sign_record(KEY, record(3)))
            assert e.value.code == NakCode.AUTH_FAILED
        assert stored(emu.port) == old
        with Session(emu.port) as s:
            back = flash.flash_and_verify(s, new, key=KEY)
        assert back["sequence"] == 2 and stored(emu.port) == new
        # Replaying the older signed record is refused by the sequence rule.
        with Session(emu.port) as s, pytest.raises(NakError) as e:
            s.write_calib(old, auth_tag=station_key.sign_record(KEY, old))
        assert "sequence" in e.value.text
        # No message carries the key: not INFO, not STATS, not CALIB.
        with Session(emu.port) as s:
            seen: list[bytes] = []
            feed = s._decoder.feed
            s._decoder.feed = lambda data: seen.append(bytes(data)) or feed(data)  # type: ignore[method-assign]
            s.hello()
            s.stats()
            s.read_calib()
            with pytest.raises(NakError):
                s.request(MessageType.PROVISION_KEY, {"key": OTHER, "auth_tag": b""})
        received = b"".join(seen)
        assert len(received) > 200 and KEY[:8] not in received
        emu.kill()
    # The key lives in its own power-safe store, not in the calibration slots.
    key_slots = list((store / "key").glob("slot_*.bin"))
    assert key_slots and any(KEY in p.read_bytes() for p in key_slots)
    assert not any(KEY in p.read_bytes() for p in store.glob("slot_*.bin"))
    with Emulator(tmp_path / "b", store) as emu:
        with Session(emu.port) as s, pytest.raises(NakError) as e:
            s.write_calib(record(3))
        assert e.value.code == NakCode.AUTH_FAILED
        # Re-keying: refused unsigned or signed by a wrong key, taken when signed by the current key.
        code, out = provision(emu.port, wrong)
        assert code != 0 and "AUTH_FAILED" in out and "--current-key-file" in out
        code, out = provision(emu.port, wrong, "--current-key-file", str(wrong))
        assert code != 0 and "AUTH_FAILED" in out
        code, out = provision(emu.port, wrong, "--current-key-file", str(right))
        assert code == 0, out
        with Session(emu.port) as s:
            with pytest.raises(NakError):
                s.write_calib(record(3), auth_tag=station_key.sign_record(KEY, record(3)))
            s.write_calib(record(3), auth_tag=station_key.sign_record(OTHER, record(3)))
        assert stored(emu.port) == record(3)


def test_calibrate_flash_signs_with_the_env_key_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    right = key_file(tmp_path, "right.key", KEY)
    with Emulator(tmp_path / "emu", tmp_path / "store") as emu:
        assert provision(emu.port, right)[0] == 0
        monkeypatch.setenv(station_key.ENV_KEY_FILE, str(right))
        with Session(emu.port) as s:
            flash.flash_and_verify(s, record(7))
        assert stored(emu.port) == record(7)


def test_provisioning_is_refused_under_write_protect(tmp_path: Path) -> None:
    with Emulator(tmp_path / "emu", tmp_path / "store") as emu:
        emu.set_write_protect(True)
        code, out = provision(emu.port, key_file(tmp_path, "k", KEY))
        assert code != 0 and "WRITE_PROTECTED" in out
        with Session(emu.port) as s:
            assert not Capability(s.hello()["capabilities"]) & Capability.STATION_KEY


@pytest.mark.parametrize(
    ("text", "why"),
    [
        ("zz" * 32, "hex digits"),
        ("ab" * 8 + "a", "hex digits"),
        ("ab" * 15, "15 bytes"),
        ("ab" * 65, "65 bytes"),
    ],
)
def test_bad_key_files_are_refused_before_the_link(tmp_path: Path, text: str, why: str) -> None:
    p = tmp_path / "bad.key"
    p.write_text(text)
    code, out = provision("/nonexistent/port", p)
    assert code != 0 and why in out


def test_generate_never_overwrites(tmp_path: Path) -> None:
    p = key_file(tmp_path, "k", KEY)
    code, out = provision("/nonexistent/port", p, "--generate")
    assert code != 0 and "never overwrites" in out and p.read_text().strip() == KEY.hex()


def test_provision_key_is_a_message_type() -> None:
    assert int(MessageType.PROVISION_KEY) == 0x10


def test_calibrate_cli_flash_with_and_without_the_key(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """`dotcal calibrate --port --flash --yes`: refused clearly without the key,
    stored when DOTCAL_STATION_KEY_FILE names the right one."""

    right = key_file(tmp_path, "right.key", KEY)
    args = [
        "calibrate",
        "--port",
        "",
        "--target",
        TEST_SCENARIO["target"],
        "--views",
        "12",
    ]
    with Emulator(tmp_path / "emu", tmp_path / "store") as emu:
        args[2] = emu.port
        assert provision(emu.port, right)[0] == 0
        db = ["--db", str(tmp_path / "db"), "--flash", "--yes"]
        monkeypatch.delenv(station_key.ENV_KEY_FILE, raising=False)
        r = CliRunner().invoke(main, [*args, *db])
        assert r.exit_code != 0 and "AUTH_FAILED" in r.output, r.output
        with Session(emu.port) as s:
            assert not s.hello()["calib_present"]
        monkeypatch.setenv(station_key.ENV_KEY_FILE, str(right))
        r = CliRunner().invoke(main, [*args, *db, "--json"])
        assert r.exit_code == 0, r.output
        crc = json.loads(r.output[r.output.index("{") :])["flash"]["crc"]
        with Session(emu.port) as s:
            info = s.hello()
        assert info["calib_present"] and f"{info['calib_crc']:08x}" == crc
