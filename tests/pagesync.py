"""Waiting for the pages: :func:`settle` and the apps it knows (:func:`track`).

A module of its own (not ``conftest``): pytest imports ``tests/conftest.py`` as ``conftest``
while the test modules import ``tests.conftest``, two module objects; the registry here is one.
"""

from __future__ import annotations

import weakref

#: The apps the fixtures started (and any test registered with :func:`track`), for
#: :func:`settle`.
_APPS: weakref.WeakSet = weakref.WeakSet()


def track(app):
    """Let :func:`settle` (without an app) wait for ``app``'s pages too; returns ``app``."""
    _APPS.add(app)
    return app


def settle(app=None, timeout: float = 20.0) -> None:
    """Wait until every connected page shows the review state's newest snapshot: the pages'
    panels are updated off the change's call (:meth:`app.server.FingervizApp.flush_pages`),
    as a browser sees them a moment after the change. Without ``app``: every tracked app.
    The test helpers that act as a person (a click, Enter, a drag) call it before they
    return, and a test calls it after it changes the state directly, before it reads a page."""
    for each in [app] if app is not None else list(_APPS):
        assert each.flush_pages(timeout), f"the pages were not up to date within {timeout} s"
