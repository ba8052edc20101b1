"""Cells of the small files a study keeps by hand (marks, participants)."""

from __future__ import annotations


def text_or_none(value: object) -> str | None:
    """A cell's text, stripped; None for a missing or blank cell."""
    return None if value is None or str(value).strip() == "" else str(value).strip()
