"""A local metric CRS per study region (pyproj), so that no degree is ever taken for a metre."""

from __future__ import annotations

import numpy as np
from pyproj import CRS
from pyproj.aoi import AreaOfInterest
from pyproj.database import query_utm_crs_info

WGS84 = CRS.from_epsg(4326)


def local_crs(lon_deg: np.ndarray, lat_deg: np.ndarray) -> CRS:
    """The UTM zone (WGS 84) holding the middle of these points."""
    lon, lat = float(np.nanmedian(lon_deg)), float(np.nanmedian(lat_deg))
    found = query_utm_crs_info(datum_name="WGS 84",
                               area_of_interest=AreaOfInterest(lon, lat, lon, lat))
    if not found:
        raise ValueError(f"no UTM zone for lon {lon}, lat {lat}")
    return CRS.from_epsg(int(found[0].code))
