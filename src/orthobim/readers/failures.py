"""The errors every format reader raises for a file it cannot read, worded the same way.

Third-party readers fail with their own exceptions, and libE57's messages run to 20 lines:
each format reader catches them and raises one of these instead, so that the user sees one
line naming the file and the fix.
"""

from __future__ import annotations

from pathlib import Path

from orthobim.errors import ScanReadError


def reason(exc: BaseException) -> str:
    """The first line of an exception's message, prefixed by its type, at most 160 characters.

    >>> reason(ValueError("bad header\\nline 2 of libE57's story"))
    'ValueError: bad header'
    """
    text = str(exc).strip()
    first = text.splitlines()[0].strip() if text else ""
    if len(first) > 160:
        first = first[:157] + "..."
    return f"{type(exc).__name__}: {first}" if first else type(exc).__name__


def unreadable(path: Path, kind: str, exc: BaseException) -> ScanReadError:
    """The error for a file its format's library cannot parse (``kind``: "PLY", "LAS/LAZ", ...)."""
    return ScanReadError(
        f"{path.name} is not a readable {kind} file ({reason(exc)}): it may be truncated or corrupt; "
        "re-export or re-copy it, and check that its extension matches its format"
    )


def truncated(path: Path, declared: int, found: int) -> ScanReadError:
    """The error for a file holding fewer points than its header declares."""
    return ScanReadError(
        f"{path.name} is truncated: its header declares {declared:,} points but it holds {found:,}; "
        "re-export or re-copy it"
    )
