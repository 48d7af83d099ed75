"""Alembic environment of the classroom database (server/database.py).

A package so that ``env.py``, ``script.py.mako`` and ``versions/`` install with the
server; :meth:`adaptlab.server.database.Database.upgrade` points Alembic here in code, so no
``alembic.ini`` is needed.
"""
