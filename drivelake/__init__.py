"""drivelake: naturalistic-driving recordings as a queryable lake (CLI and demo live here)."""

__version__ = "0.1.0"
