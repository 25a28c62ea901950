"""Snapshot and case schemas (JSON Schema) and per-solver field-alias tables, as data."""
