"""The explorer's layout: videos side by side, signals under them, map and text to the side."""

from __future__ import annotations

import rerun.blueprint as rrb

from drivelake.explorer.data import ExplorerData


def blueprint(data: ExplorerData) -> rrb.Blueprint:
    signals = rrb.Vertical(
        rrb.TimeSeriesView(origin="signals/speed", name="speed (m/s)"),
        rrb.TimeSeriesView(origin="signals/motion", name="M1, M2 (px) and turn peaks"),
        rrb.TimeSeriesView(origin="signals/signage", name="stop sign / traffic light box area"),
        rrb.TimeSeriesView(origin="signals/yaw",
                           name="head yaw (deg, + = left), ±threshold, scans"),
        rrb.TimeSeriesView(origin="signals/vehicles", name="vehicles in view"),
    )
    videos = rrb.Horizontal(rrb.Spatial2DView(origin="scene", name="scene"),
                            rrb.Spatial2DView(origin="cabin", name="cabin"))
    side = rrb.Vertical(rrb.Spatial2DView(origin="map", name="GPS (m from the mark, north up)"),
                        rrb.TextDocumentView(origin="summary", name="visit_summary"),
                        rrb.TextLogView(origin="events", name="events"))
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(videos, signals, row_shares=[3, 4]), side,
                       column_shares=[3, 1]),
        rrb.TimePanel(timeline="ts_utc"),
        collapse_panels=True,
    )
