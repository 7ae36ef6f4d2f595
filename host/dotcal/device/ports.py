"""Finding dotcal cameras among the serial ports by their USB id."""

from __future__ import annotations

#: USB VID:PID of dotcal cameras: the Linux Foundation's "Multifunction
#: Composite Gadget" (1d6b:0104), which a board's libcomposite gadget setup
#: presents unless it is given its own ID. Override with --usb-id or the
#: DOTCAL_USB_ID environment variable.
DEFAULT_USB_ID = "1d6b:0104"


def parse_usb_id(text: str) -> tuple[int, int]:
    """'1d6b:0104' -> (0x1d6b, 0x0104); ValueError names the bad text."""
    parts = text.strip().lower().split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        vid, pid = (int(p, 16) for p in parts)
        if not (0 <= vid <= 0xFFFF and 0 <= pid <= 0xFFFF):
            raise ValueError
    except ValueError:
        raise ValueError(f"USB id {text!r}: write VID:PID in hex, e.g. {DEFAULT_USB_ID}") from None
    return vid, pid


def discover_ports(usb_id: str = DEFAULT_USB_ID) -> list[str]:
    """Serial ports of attached USB devices with this VID:PID, sorted."""
    from serial.tools import list_ports

    vid, pid = parse_usb_id(usb_id)
    return sorted(p.device for p in list_ports.comports() if p.vid == vid and p.pid == pid)
