"""Alembic's entry point for the classroom database.

:meth:`adaptlab.server.database.Database.upgrade` hands over an open connection in
``config.attributes["connection"]`` (its transaction, its SQLite pragmas, its lock).
Without one, e.g. ``alembic -c some.ini upgrade head`` by hand, the URL comes from the
config's ``sqlalchemy.url``; ``--sql`` (offline) writes the SQL instead of running it.
A new revision: ``alembic -c <ini with script_location = server/migrations> revision
--autogenerate -m "..."``, then read and correct what it wrote.
"""

from __future__ import annotations

from alembic import context
from sqlalchemy.engine import Connection

from adaptlab.server.database import Base, Database, normalize_url

config = context.config
target_metadata = Base.metadata


def _configure(connection: Connection) -> None:
    context.configure(
        connection=connection,
        target_metadata=target_metadata,
        # SQLite cannot ALTER most things; batch mode copies the table instead.
        render_as_batch=connection.dialect.name == "sqlite",
    )
    with context.begin_transaction():
        context.run_migrations()


def run_offline() -> None:
    url = normalize_url(config.get_main_option("sqlalchemy.url") or "")
    context.configure(
        url=url,
        target_metadata=target_metadata,
        literal_binds=True,
        render_as_batch=url.get_backend_name() == "sqlite",
    )
    with context.begin_transaction():
        context.run_migrations()


def run_online() -> None:
    connection = config.attributes.get("connection")
    if connection is not None:
        _configure(connection)
        return
    database = Database(config.get_main_option("sqlalchemy.url") or "")
    try:
        with database.engine.begin() as connection:
            _configure(connection)
    finally:
        database.close()


if context.is_offline_mode():
    run_offline()
else:
    run_online()
