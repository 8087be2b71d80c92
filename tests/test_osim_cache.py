"""The OpenSim export's fit cache (fivelink.export.osim_fits): JSON keyed by everything a fit
depends on, the same fits bitwise when read back, a moved point or a broken file fitted again."""

from __future__ import annotations

import dataclasses

import numpy as np

import fivelink as fl
from fivelink.export import osim_fits as osim


def test_cached_fits_equal_fresh_ones_bitwise_and_the_key_follows_the_data(paths, tmp_path, monkeypatch):
    monkeypatch.setenv("FIVELINK_CACHE_DIR", str(tmp_path / "cache"))
    first = osim.fit_paths(paths)  # an empty cache: fits and stores
    again = osim.fit_paths(paths)  # reads
    files = list((tmp_path / "cache" / "osim-fits").glob("*.json"))
    assert len(files) == 1
    assert set(again) == set(first) == {"FPL", "EPL", "EPB"}
    for name, fs in first.items():
        assert set(again[name]) == set(fs)
        for k, f in fs.items():
            other = again[name][k]
            assert other.coordinates == f.coordinates and other.order == f.order
            assert np.array_equal(other.coefficients, f.coefficients)
            assert other.arm_max_mm == f.arm_max_mm
    # a moved control point is another key
    t = paths.tendons[paths.names.index("FPL")]
    p = t.points[0]
    moved = dataclasses.replace(t, points=(dataclasses.replace(p, position=p.position + 1e-4), *t.points[1:]))
    pm2 = fl.compile_paths(paths.thumb, [moved if x.name == "FPL" else x for x in paths.tendons])
    assert osim._fit_key(pm2, 0) != osim._fit_key(paths, 0)
    # a broken file is fitted again, not trusted
    files[0].write_text("{not json")
    assert osim._read_fits(files[0]) is None
