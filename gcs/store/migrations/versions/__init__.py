"""Schema revisions of the store, oldest first: ``NNNN_what.py`` with ``revision = "NNNN"``."""
