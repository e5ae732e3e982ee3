"""The seeded benchmark generator (PAPER_NOTES 4.2) and a smoke run of the tables benchmark."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from gcs.bench import tables
from gcs.bench.generator import gen_scenario
from gcs.planning.geometry import is_convex, ring_array


@pytest.mark.parametrize(("k", "m"), [(2, 2), (5, 8), (3, 5)])
def test_generator_properties(k, m):
    sc = gen_scenario(7, k, m)
    assert len(sc.uavs) == k and len(sc.regions) == m
    target = 2.5 * (1000 + 2000 / m)
    for r in sc.regions:
        assert is_convex(ring_array(r.shape))
        assert 0.75 * target <= r.shape.area <= 1.25 * target
    for a, b in itertools.combinations(sc.regions, 2):
        assert a.shape.distance(b.shape) >= 5.0
    starts = np.array([u.start for u in sc.uavs])
    d = np.linalg.norm(starts[:, None] - starts[None], axis=2)
    assert d.max() <= 2.0  # "UAVs launched within two meters"
    assert all(
        min(r.shape.exterior.coords, key=lambda p: p[1])[1] > starts[:, 1].max() for r in sc.regions
    )


def test_regions_depend_on_seed_and_m_only():
    a, b = gen_scenario(3, 2, 4), gen_scenario(3, 5, 4)
    assert [r.polygon for r in a.regions] == [r.polygon for r in b.regions]
    assert gen_scenario(3, 2, 4) == gen_scenario(3, 2, 4)
    assert gen_scenario(4, 2, 4).regions != a.regions
    ind = gen_scenario(3, 2, 4, independent=True)
    assert ind.regions != a.regions


def test_tables_smoke(tmp_path):
    res = tables.run(seeds=1, ks=(2, 3), ms=(2, 3), out=tmp_path, progress=False)
    s = res["summary"]
    assert s["cells"] == 4
    assert s["exact_never_worse"]
    assert 0.8 < s["mean_ratio"] < 1.1
    assert (tmp_path / "tables.csv").read_text().count("\n") == 9  # header + 4 cells x 2
    assert "Summary" in (tmp_path / "tables.md").read_text()
