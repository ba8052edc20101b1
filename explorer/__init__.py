"""Rerun recordings of a visit or a drive: `drivelake view`."""
