"""Shared argument checks of :mod:`stereoslam.imgproc`."""

from __future__ import annotations

from stereoslam.errors import InputError

BORDERS = {"zero": 0, "reflect101": 1}


def border_code(border: str) -> int:
    """Map a border name to the kernels' integer code, rejecting unknown names."""
    try:
        return BORDERS[border]
    except (KeyError, TypeError):
        raise InputError(
            f"border must be one of {sorted(BORDERS)}; got {border!r}"
        ) from None
