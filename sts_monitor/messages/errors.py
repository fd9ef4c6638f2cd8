"""The wire level's two errors: bytes that are no message of the type, and a message refused by a check."""

from __future__ import annotations


class CdrError(ValueError):
    """The buffer is not a classic-CDR message of the expected type."""


class ForeignEncoding(CdrError):
    """The buffer is CDR of an encapsulation our codec does not read (parameter lists, XCDR2):
    another decoder (rclpy's) may read it. Every other :class:`CdrError` means no decoder can."""


class MessageRejected(CdrError):
    """A message refused by :mod:`sts_monitor.messages.validation` (a bad stamp, beyond a cap); the text
    says which field. A :class:`CdrError`, so a caller that only knows that one still drops it; a
    caller with a fallback decoder must catch this one first and not fall back."""
