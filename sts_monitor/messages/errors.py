"""The wire level's two errors: bytes that are no message of the type, and a message refused by a check."""

from __future__ import annotations


class CdrError(ValueError):
    """The buffer is not a little-endian classic-CDR message of the expected type."""


class MessageRejected(CdrError):
    """A message refused by :mod:`sts_monitor.messages.validation` (a bad stamp, beyond a cap); the text
    says which field. A :class:`CdrError`, so a caller that only knows that one still drops it; a
    caller with a fallback decoder must catch this one first and not fall back."""
