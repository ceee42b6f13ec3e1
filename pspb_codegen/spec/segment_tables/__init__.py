"""Shipped body-segment parameter tables (data only; see PROVENANCE.md)."""
