"""The one base of every error dotcal reports to its user.

A DotcalError's message alone says what went wrong and what to do about it;
the command line prints it on one line and exits with status 1 (cli/__init__.py),
and other front ends show it as it is. Each subclass also keeps the built-in
base it had (ValueError, RuntimeError), so existing `except` clauses still hold.
Anything else that escapes is a defect and keeps its traceback.
"""

from __future__ import annotations


class DotcalError(Exception):
    """An error with a message for the user."""


class CalibrationError(DotcalError, ValueError):
    """The views cannot be solved as given (too few, of different sizes), or the solved
    model cannot be flashed (its distortion cannot be undone over the whole image)."""
