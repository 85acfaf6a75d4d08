"""Data collection and results folders."""
