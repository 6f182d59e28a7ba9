"""Helpers of the route-file tests: the published schemas, a curvy Arctic polyline."""
from __future__ import annotations

import numpy as np
import pytest

from pipeline.core.paths import resolve_data_dir

#: EPSG:3413 (NSIDC polar stereographic north) as a proj string.
EPSG3413 = "+proj=stere +lat_0=90 +lat_ts=70 +lon_0=-45 +x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs +type=crs"
SCHEMAS = resolve_data_dir() / "schemas"


def schema(name: str):
    """The published XSD ``name`` of the shared data directory as an ``xmlschema`` schema."""
    xmlschema = pytest.importorskip("xmlschema")
    path = SCHEMAS / name
    if not path.is_file():
        pytest.skip(f"{path} not available (shared data directory)")
    return xmlschema.XMLSchema(str(path))


def wiggly_path(n: int = 3000) -> np.ndarray:
    """A curvy planner-like polyline (n, 2) in Canadian Arctic planning units (100 km), then one long
    straight segment (the kind of edge a graph route has), from (-11.5, -15) to (-7.5, -10.5)."""
    t = np.linspace(0.0, 1.0, n)
    x = -11.5 + 3.0 * t + 0.35 * np.sin(9.0 * np.pi * t)
    y = -15.0 + 3.0 * t + 0.25 * np.sin(5.0 * np.pi * t) ** 3
    return np.vstack([np.column_stack([x, y]), [[-7.5, -10.5]]])
