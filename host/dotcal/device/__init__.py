"""The camera at the other end of the link: the wire protocol, the serial session, and what the
host asks of a camera (identity, stored calibration, measurements, a new calibration to flash)."""
