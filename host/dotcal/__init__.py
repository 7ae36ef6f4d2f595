"""dotcal: dot-board camera calibration for smart cameras on production lines."""

__version__ = "0.1.0"
