"""Subcommands of the ``gcs`` CLI (one module each, ``register(subparsers)``)."""
