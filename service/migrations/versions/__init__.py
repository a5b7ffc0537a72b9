"""Revisions of the schema, oldest first (Alembic reads the files, not this package)."""
