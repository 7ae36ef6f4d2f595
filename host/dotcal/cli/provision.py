"""`dotcal provision-key --port PORT --key-file FILE`: give a camera its
station key (common/PROTOCOL.md, "Station key")."""

from __future__ import annotations

from pathlib import Path

import click

from dotcal.cli.options import answer_timeout_option, port_option
from dotcal.device.link import NakError, Session
from dotcal.device.protocol import Capability, NakCode
from dotcal.device.station_key import read_key_file, sign_new_key, write_new_key_file


@click.command("provision-key", short_help="Set the station key that must sign every calibration write.")
@port_option
@click.option(
    "--key-file",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="The key: hex text, 16..64 bytes. With --generate: created with a fresh random key.",
)
@click.option("--generate", is_flag=True, help="Create --key-file with a new random 32-byte key first.")
@click.option(
    "--current-key-file",
    type=click.Path(dir_okay=False, exists=True, path_type=Path),
    help="Re-keying: the key the camera holds now, which must sign the new one.",
)
@answer_timeout_option
def provision_command(
    port: str, key_file: Path, generate: bool, current_key_file: Path | None, timeout: float
) -> None:
    """Set the station key of the camera on PORT.

    Once a key is set, the camera stores only calibrations signed with it
    (HMAC-SHA-256; `dotcal calibrate --flash` signs with the key file named by
    DOTCAL_STATION_KEY_FILE). The key can never be read back. A camera that
    already has a key takes a new one only when --current-key-file signs it.
    Provision on a trusted bench: the key crosses the cable in clear once.

    Example: dotcal provision-key --port /dev/ttyACM0 --key-file line3.key --generate
    """
    try:
        if generate:
            try:
                key = write_new_key_file(key_file)
            except FileExistsError:
                raise click.ClickException(f"{key_file}: exists; --generate never overwrites a key") from None
        else:
            key = read_key_file(key_file)
        tag = sign_new_key(read_key_file(current_key_file), key) if current_key_file else b""
        with Session(port, timeout=timeout) as s:
            s.provision_key(key, tag)
            info = s.hello()
    except NakError as exc:
        if exc.code == NakCode.AUTH_FAILED and not current_key_file:
            raise click.ClickException(f"{exc}; pass --current-key-file to re-key") from None
        raise
    if not Capability(info["capabilities"]) & Capability.STATION_KEY:
        raise click.ClickException(f"{port}: the camera acknowledged the key but INFO does not report one")
    serial = info["serial"]
    click.echo(f"{port}: station key set ({len(key)} bytes, camera {serial}); writes must now be signed")
