"""``python -m gcs.store [TARGET] [--upgrade]``: the schema revision of a store and its rows.

TARGET is a data directory (its ``gcs.sqlite``) or an SQLAlchemy URL; without one, the ``db`` of
the settings (``GCS_DB``, ``GCS_DATA_DIR``). Prints the database's revision, this code's head and
the row count of each table; ``--upgrade`` first migrates to head (as opening the service does).
Errors are one line on stderr, exit code 2 for bad settings, 1 for a database problem.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sqlalchemy import func, inspect, select

from gcs.config import settings_from
from gcs.errors import GCSError, StoreError
from gcs.store.engine import current_revision, head_revision, make_engine, migrate
from gcs.store.models import Base
from gcs.store.store import DB_FILE


def _url(target: str | None, create: bool) -> str:
    if target is None:
        db = settings_from({}).db
        assert db is not None
        return db
    if "://" in target:
        return target
    path = Path(target).expanduser().resolve()
    if not path.is_dir():
        raise StoreError(f"{target}: no such data directory (or give an SQLAlchemy URL)")
    if not create and not (path / DB_FILE).exists():
        raise StoreError(f"{target}: no {DB_FILE} in this directory (--upgrade creates it)")
    return f"sqlite:///{path / DB_FILE}"


def info(url: str, upgrade: bool = False) -> list[str]:
    """The report lines for the database at ``url``."""
    engine = make_engine(url)
    try:
        if upgrade:
            migrate(engine)
        with engine.connect() as conn:
            revision = current_revision(conn)
            tables = set(inspect(conn).get_table_names())
            lines = [
                f"database {engine.url.render_as_string(hide_password=True)}",
                f"revision {revision or '(empty)'} (head {head_revision()})",
            ]
            for table in Base.metadata.sorted_tables:
                if table.name in tables:
                    count = conn.execute(select(func.count()).select_from(table)).scalar()
                    lines.append(f"  {table.name:<12} {count}")
        return lines
    except GCSError:
        raise
    except Exception as exc:
        raise StoreError(f"cannot read database {url}: {exc}") from None
    finally:
        engine.dispose()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m gcs.store", description=__doc__.split("\n")[0])
    parser.add_argument("target", nargs="?", help="data directory or SQLAlchemy URL")
    parser.add_argument("--upgrade", action="store_true", help="migrate to head first")
    args = parser.parse_args(argv)
    try:
        print("\n".join(info(_url(args.target, args.upgrade), args.upgrade)))
    except GCSError as exc:
        print(f"gcs.store: error: {exc}", file=sys.stderr)
        return exc.exit_code
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
