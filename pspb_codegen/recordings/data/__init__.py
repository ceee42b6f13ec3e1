"""Shipped recordings (data only; see PROVENANCE.md)."""
