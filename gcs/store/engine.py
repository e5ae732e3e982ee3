"""The database engine of the store and its schema migrations.

SQLite connections get, on every connect (an event listener): ``journal_mode=WAL``,
``synchronous=NORMAL`` (a committed transaction survives a crash of the process; an OS crash
or power cut may lose the last few), ``foreign_keys=ON`` and a ``busy_timeout``. pysqlite's own
transaction handling is switched off and the store emits ``BEGIN`` itself: plain ``BEGIN`` for
reads, ``BEGIN IMMEDIATE`` for writes (execution option ``sqlite_immediate``), so two writers
queue on the busy timeout instead of failing with "database is locked" when a read
transaction turns into a write.

Migrations are the Alembic revisions in ``migrations/versions``, found next to this file (works
from an installed package), applied to head at open in one immediate transaction.
"""

from __future__ import annotations

import os
import sqlite3
import time
from pathlib import Path
from typing import Any

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Connection, Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.exc import ArgumentError, NoSuchModuleError, SQLAlchemyError

from gcs.errors import SchemaVersionError, StoreError
from gcs.store.rows import dumps_json, one_line

MIGRATIONS = Path(__file__).resolve().parent / "migrations"
DEFAULT_BUSY_TIMEOUT_MS = 15_000
MIGRATION_LOCK = 0x6763_736D  # PostgreSQL advisory lock key of migrations ("gcsm")


def make_engine(url: str, busy_timeout_ms: int = DEFAULT_BUSY_TIMEOUT_MS) -> Engine:
    """An engine for ``url``; SQLite gets the pragmas and explicit transactions above."""
    try:
        parsed = make_url(url)
    except ArgumentError as exc:
        raise StoreError(f"bad database URL {url!r}: {exc}") from None
    is_sqlite = parsed.get_backend_name() == "sqlite"
    kwargs: dict[str, Any] = {"json_serializer": dumps_json}
    if is_sqlite:
        database = parsed.database or ""
        if database in ("", ":memory:") or database.startswith("file::memory:"):
            raise StoreError("an in-memory SQLite database is not supported: give a file")
        kwargs["connect_args"] = {"check_same_thread": False, "timeout": busy_timeout_ms / 1000}
        _create_private(database)
    else:
        kwargs["pool_pre_ping"] = True
    try:
        engine = create_engine(parsed, **kwargs)
    except (ArgumentError, NoSuchModuleError, ImportError) as exc:
        raise StoreError(f"cannot use database URL {parsed!r}: {exc}") from None
    if is_sqlite:
        _sqlite_setup(engine, busy_timeout_ms)
    return engine


def _create_private(database: str) -> None:
    """Create the SQLite file with mode 0600 when it does not exist yet: it holds the site's
    missions, the token hashes and the audit log, so no other local user may read it (SQLite
    gives its -wal and -shm files the mode of the database file)."""
    if database.startswith("file:"):
        return  # a URI filename: left to SQLite
    path = Path(database).expanduser()
    if path.exists() or not path.parent.is_dir():
        return  # an existing file keeps its mode; a missing directory fails in SQLite's words
    try:
        os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600))
    except FileExistsError:
        pass
    except OSError as exc:
        raise StoreError(f"cannot create database file {path}: {exc.strerror}") from None


def _sqlite_setup(engine: Engine, busy_timeout_ms: int) -> None:
    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_connection: Any, _record: Any) -> None:
        dbapi_connection.isolation_level = None  # autocommit at the driver: we emit BEGIN
        cursor = dbapi_connection.cursor()
        try:
            cursor.execute(f"PRAGMA busy_timeout = {int(busy_timeout_ms)}")
            _wal(cursor, busy_timeout_ms / 1000)
            cursor.execute("PRAGMA synchronous = NORMAL")
            cursor.execute("PRAGMA foreign_keys = ON")
        finally:
            cursor.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn: Connection) -> None:
        immediate = conn.get_execution_options().get("sqlite_immediate", False)
        conn.exec_driver_sql("BEGIN IMMEDIATE" if immediate else "BEGIN")


def _wal(cursor: Any, timeout_s: float) -> None:
    """``journal_mode = WAL``, tried again while another connection holds the lock it needs:
    on a fresh file opened by several processes at once, the switch can be answered "database
    is locked" at once: SQLite does not run the busy handler for it, so the busy timeout does
    not help (a first open failed so now and then: test_concurrent_first_opens)."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:  # WAL is kept in the file: after its first open there is nothing to switch
            if str(cursor.execute("PRAGMA journal_mode").fetchone()[0]).lower() == "wal":
                return
            cursor.execute("PRAGMA journal_mode = WAL")
            return
        except sqlite3.OperationalError as exc:
            if "locked" not in str(exc) or time.monotonic() > deadline:
                raise
            time.sleep(0.02)


def alembic_config(connection: Connection | None = None) -> Config:
    """An Alembic config on the packaged scripts; ``connection`` is used by ``env.py``."""
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.attributes["connection"] = connection
    return cfg


def head_revision() -> str:
    """The newest revision this code knows."""
    head = ScriptDirectory.from_config(alembic_config()).get_current_head()
    assert head is not None
    return head


def current_revision(connection: Connection) -> str | None:
    """The revision the database is at (None for an empty database)."""
    return MigrationContext.configure(connection).get_current_revision()


def migrate(engine: Engine, target: str = "head") -> str:
    """Upgrade the database to ``target`` and return its revision.

    Raises :class:`SchemaVersionError` when the database is at a revision this code does not
    know (written by a newer GCS) and :class:`StoreError` when it cannot be opened.
    """
    script = ScriptDirectory.from_config(alembic_config())
    try:
        with engine.connect() as raw:
            conn = raw.execution_options(sqlite_immediate=True)
            with conn.begin():
                if engine.dialect.name == "postgresql":  # one migrator at a time (SQLite: the
                    # immediate transaction already is)
                    conn.exec_driver_sql(f"SELECT pg_advisory_xact_lock({MIGRATION_LOCK})")
                current = current_revision(conn)
                if current is not None and not _known(script, current):
                    raise SchemaVersionError(
                        f"database {engine.url.render_as_string(hide_password=True)} is at schema "
                        f"revision {current!r}, newer than this GCS knows "
                        f"(head {script.get_current_head()!r}): upgrade the GCS or use another "
                        "database"
                    )
                command.upgrade(alembic_config(conn), target)
                revision = current_revision(conn)
    except SQLAlchemyError as exc:
        message = one_line(exc.orig if getattr(exc, "orig", None) is not None else exc)
        url = engine.url.render_as_string(hide_password=True)
        raise StoreError(f"cannot open database {url}: {message}") from None
    assert revision is not None
    return revision


def _known(script: ScriptDirectory, revision: str) -> bool:
    try:
        return script.get_revision(revision) is not None
    except Exception:  # alembic raises several kinds for an unknown id
        return False
