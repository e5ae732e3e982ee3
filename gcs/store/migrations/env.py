"""Alembic environment of the store.

Online: the store passes an open connection (in a transaction) as
``config.attributes["connection"]``. Without one, a URL is taken from the ``sqlalchemy.url``
option or ``GCS_DB`` (command-line use: ``alembic -c gcs/store/alembic.ini ...``). Offline
(``--sql``) renders the SQL for that URL's dialect.
"""

from __future__ import annotations

import os

from alembic import context

from gcs.store.models import Base

config = context.config
target_metadata = Base.metadata


def _url() -> str:
    url = config.get_main_option("sqlalchemy.url") or os.environ.get("GCS_DB")
    if not url:
        raise SystemExit("no database: set sqlalchemy.url in alembic.ini or GCS_DB")
    return url


def _configure(**kwargs) -> None:
    context.configure(
        target_metadata=target_metadata,
        render_as_batch=True,  # SQLite cannot ALTER most things: batch copies the table
        compare_type=True,
        **kwargs,
    )


def run_offline() -> None:
    _configure(url=_url(), literal_binds=True, dialect_opts={"paramstyle": "named"})
    with context.begin_transaction():
        context.run_migrations()


def run_online() -> None:
    connection = config.attributes.get("connection")
    if connection is not None:
        _configure(connection=connection)
        with context.begin_transaction():
            context.run_migrations()
        return
    from gcs.store.engine import make_engine

    engine = make_engine(_url())
    try:
        with engine.connect() as conn:
            conn = conn.execution_options(sqlite_immediate=True)
            _configure(connection=conn)
            with context.begin_transaction():
                context.run_migrations()
    finally:
        engine.dispose()


if context.is_offline_mode():
    run_offline()
else:
    run_online()
