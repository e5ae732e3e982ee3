"""Fixtures of the store tests: a fresh Store on a real SQLite file in ``tmp_path``."""

from __future__ import annotations

import pytest

from gcs.store import Store


@pytest.fixture
def store(tmp_path):
    with Store.open(tmp_path / "data") as s:
        yield s


@pytest.fixture
def mission(store):
    return store.create_mission("Binsted", {"regions": [{"name": "r1"}]}, {"pattern": "spiral"})
