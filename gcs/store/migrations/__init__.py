"""Alembic environment and revisions of the store (a package so that setuptools ships them)."""
