"""Errors and warnings that camplace raises on purpose.

Every error that a user can cause (a bad file, a bad config key, an impossible request)
is a :class:`CamplaceError`.  Its message is one line that names the file, the key or the
value and says what was expected; the command line prints it as
``camplace: error: <message>`` and exits non-zero, without a traceback.
"""

from __future__ import annotations


class CamplaceError(Exception):
    """Base class of the errors camplace reports to the user in one line."""

    exit_code = 1


class ConfigError(CamplaceError, ValueError):
    """A lab or layout file, or an option, has a bad key, type or value."""

    exit_code = 2


class C3DError(CamplaceError, OSError):
    """A C3D file cannot be read, or holds nothing camplace can use."""


class InfeasibleError(CamplaceError):
    """A placement request cannot be met; the message names the constraint and, where it
    can be computed, what would fit.  Exit code 2, as for a bad option: the request is
    what must change."""

    exit_code = 2


class CamplaceWarning(UserWarning):
    """Something the user should know about their data (not an error)."""
