"""No-go ice: mask, buffered convex pieces, filtered roadmap, vessel limits."""
from __future__ import annotations

import numpy as np
import pytest
import shapely

from pipeline.arctic.ice import IceError, build_ice_pieces, check_endpoints_free, filter_roadmap, nogo_mask
from pipeline.arctic.params import ICE_CLASS_LIMITS, ObstacleParams, VesselParams
from pipeline.stages.params import ParamsError, params_from_dict


def _raster():
    xs = np.arange(10) * 0.25 + 0.125
    ys = np.arange(8) * 0.25 + 0.125
    sic = np.zeros((8, 10))
    sic[2:6, 4:6] = 0.9          # a block of heavy ice
    sic[0, 0] = np.nan           # unknown water cell
    water = np.ones_like(sic, bool)
    water[7, 9] = False
    sic[7, 9] = np.nan           # land: not ice
    return xs, ys, sic, water


def test_nogo_mask_limit_unknown_and_land():
    xs, ys, sic, water = _raster()
    m = nogo_mask(sic, water, 0.7, None, True)
    assert m[2:6, 4:6].all() and m[0, 0] and not m[7, 9] and m.sum() == 9
    assert nogo_mask(sic, water, 0.7, None, unknown_is_nogo=False).sum() == 8
    assert nogo_mask(sic, water, 0.95, None, True).sum() == 1


def test_ice_pieces_are_convex_and_cover_cells_and_buffer():
    xs, ys, sic, water = _raster()
    m = nogo_mask(sic, water, 0.7, None, unknown_is_nogo=False)
    pieces, rep = build_ice_pieces(m, xs, ys, 0.25, 0.1, 0.02, (0, 0, 2.5, 2.0), tuple(ObstacleParams().buffer_factors))
    assert rep["piece_count"] == len(pieces) >= 1 and rep["n_nogo_cells"] == 8
    u = shapely.union_all([shapely.Polygon(p) for p in pieces])
    block = shapely.box(1.0, 0.5, 1.5, 1.5)
    assert u.buffer(1e-9).contains(block.buffer(0.1 - 1e-3))      # cells + buffer are closed
    assert not u.contains(shapely.Point(0.3, 0.3))
    for p in pieces:
        assert shapely.Polygon(p).convex_hull.area == pytest.approx(shapely.Polygon(p).area, rel=1e-9)


def test_no_ice_gives_no_pieces():
    xs, ys, sic, water = _raster()
    pieces, rep = build_ice_pieces(np.zeros_like(water), xs, ys, 0.25, 0.1, 0.02, (0, 0, 2.5, 2.0),
                                   tuple(ObstacleParams().buffer_factors))
    assert pieces == [] and rep["closed_area"] == 0.0


def test_filter_roadmap_and_endpoints():
    ice = [np.array([[1.0, 0.0], [2.0, 0.0], [2.0, 3.0], [1.0, 3.0]])]
    v = np.array([[0.0, 1.0], [3.0, 1.0], [1.5, 1.0], [0.5, 4.0], [2.5, 4.0]])
    e = np.array([[0, 2], [2, 1], [0, 3], [3, 4], [4, 1]])
    fv, fe, ok = filter_roadmap(v, e, ice)
    assert ok and len(fv) == 4 and len(fe) == 3            # vertex 2 and its edges gone, the detour stays
    fv, fe, ok = filter_roadmap(v, e[:2], ice)
    assert not ok
    with pytest.raises(IceError, match="start \\[1, 2\\] \\(lat, lon\\) lies in no-go ice"):
        check_endpoints_free(ice, {"start": ((1.5, 1.0), (1, 2))}, "no-go ice")


def test_vessel_limit_from_class_or_number():
    assert VesselParams().concentration_limit == 0.7
    assert VesselParams(ice_class="PC5", max_concentration=None).concentration_limit == ICE_CLASS_LIMITS["PC5"]
    assert "IACS" in VesselParams(ice_class="PC7").limit_source()
    with pytest.raises(ParamsError, match="give either max_concentration or ice_class") as err:
        params_from_dict({"vessel": {"ice_class": "PC5", "max_concentration": 0.7}}, "params.yaml")
    assert "\n" not in str(err.value)
    with pytest.raises(ParamsError, match="vessel.ice_class must be one of"):
        params_from_dict({"vessel": {"ice_class": "PC9"}}, "params.yaml")
