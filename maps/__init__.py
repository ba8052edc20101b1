"""Maps: intersections proposed from OpenStreetMap along the drives, in a local metric CRS."""
