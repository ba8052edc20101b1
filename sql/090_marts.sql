-- marts: one row per visit, and the cohort by participant and month.
-- Scan counts are NULL where they were not measured (`scans_missing` says why: no cabin
-- video, head pose not run or failed, or no bounds to measure the zones from); 0 means
-- measured and none.

CREATE OR REPLACE VIEW visit_summary AS
WITH scans AS (
    SELECT visit_id,
           count(*) FILTER (WHERE in_approach) AS n_approach,
           count(*) FILTER (WHERE in_bounds) AS n_inside,
           count(*) FILTER (WHERE near_entry) AS n_near_entry,
           max(abs(peak_yaw_deg)) FILTER (WHERE in_approach) AS max_yaw_approach_deg,
           max(abs(peak_yaw_deg)) FILTER (WHERE in_bounds) AS max_yaw_inside_deg,
           max(abs(peak_yaw_deg)) FILTER (WHERE near_entry) AS max_yaw_near_entry_deg
    FROM visit_scans GROUP BY visit_id
)
SELECT v.participant_id, d.drive_date, v.drive_id, v.visit_id, v.mark_id, m.label AS mark_label,
       b.signage, b.maneuver,
       b.entry_frame, b.entry_ts_utc, b.entry_dist_m, b.entry_rule,
       b.exit_frame, b.exit_ts_utc, b.exit_dist_m, b.exit_rule,
       epoch(b.exit_ts_utc) - epoch(b.entry_ts_utc) AS time_inside_s,
       b.exit_dist_m - b.entry_dist_m AS dist_inside_m,
       (SELECT count(*) FROM halts h WHERE h.participant_id = v.participant_id
          AND h.drive_id = v.drive_id AND h.end_frame >= v.start_frame
          AND h.start_frame <= v.end_frame) AS n_halts,
       CASE WHEN z.scans_missing IS NULL THEN coalesce(s.n_approach, 0) END AS scans_approach,
       CASE WHEN z.scans_missing IS NULL THEN coalesce(s.n_inside, 0) END AS scans_inside,
       CASE WHEN z.scans_missing IS NULL THEN coalesce(s.n_near_entry, 0) END
           AS scans_near_entry,
       s.max_yaw_approach_deg, s.max_yaw_inside_deg, s.max_yaw_near_entry_deg,
       z.scans_missing,
       coalesce(v.reason, b.reason) AS reason
FROM visits v
LEFT JOIN drives d USING (participant_id, drive_id)
LEFT JOIN marks m USING (mark_id)
LEFT JOIN bounds b USING (visit_id)
LEFT JOIN scans s USING (visit_id)
LEFT JOIN int_processor_missing p USING (participant_id, drive_id)
CROSS JOIN LATERAL (  -- the zones are measured from entry: none without bounds
    SELECT coalesce(p.headpose_missing,
                    CASE WHEN b.entry_frame IS NULL THEN 'no bounds' END) AS scans_missing) z;

CREATE OR REPLACE VIEW participant_month AS
SELECT participant_id, strftime(drive_date, '%Y-%m') AS month, signage, maneuver,
       count(*) AS visits,
       count(*) FILTER (WHERE entry_frame IS NOT NULL) AS visits_with_bounds,
       avg(scans_approach) FILTER (WHERE entry_frame IS NOT NULL) AS scans_approach_per_visit,
       avg(scans_inside) FILTER (WHERE entry_frame IS NOT NULL) AS scans_inside_per_visit,
       avg(max_yaw_near_entry_deg) AS mean_max_yaw_near_entry_deg
FROM visit_summary
GROUP BY ALL;

-- Traffic around each visit [4.4]: vehicle boxes (car, bus, truck, motorcycle) per processed
-- scene frame of the window, those seen side-on (width >= cross_traffic_min_aspect x height)
-- as cross traffic, and both as moving averages over traffic_window_s of the drive clock.
-- Where the detector ran on every Nth frame only those frames are averaged.
CREATE OR REPLACE VIEW traffic_density AS
WITH step AS (
    SELECT participant_id, drive_id, coalesce(max(every_n_frames), 1) AS every_n
    FROM objects GROUP BY ALL
), ran AS (
    SELECT participant_id, drive_id FROM int_processor_missing WHERE objects_missing IS NULL
), f AS (
    SELECT v.visit_id, v.participant_id, v.drive_id, fr.frame, fr.ts_utc
    FROM int_ok_visits v
    JOIN ran USING (participant_id, drive_id)
    JOIN frames fr ON fr.participant_id = v.participant_id AND fr.drive_id = v.drive_id
     AND fr.camera = 'scene' AND fr.frame BETWEEN v.start_frame AND v.end_frame
    LEFT JOIN step s ON s.participant_id = v.participant_id AND s.drive_id = v.drive_id
    WHERE fr.ts_utc IS NOT NULL AND fr.frame % coalesce(s.every_n, 1) = 0
), boxes AS (
    SELECT drive_id, frame, count(*) AS n_vehicles,
           count(*) FILTER (WHERE x1_px - x0_px >= param('cross_traffic_min_aspect')
                                                   * (y1_px - y0_px)) AS n_cross
    FROM objects WHERE "class" IN ('car', 'bus', 'truck', 'motorcycle')
    GROUP BY ALL
), per_frame AS (
    SELECT f.*, coalesce(b.n_vehicles, 0) AS n_vehicles, coalesce(b.n_cross, 0) AS n_cross
    FROM f LEFT JOIN boxes b USING (drive_id, frame)
)
SELECT visit_id, participant_id, drive_id, frame, ts_utc, n_vehicles, n_cross,
       avg(n_vehicles) OVER w AS vehicles_avg, avg(n_cross) OVER w AS cross_traffic_avg
FROM per_frame
WINDOW w AS (PARTITION BY visit_id ORDER BY ts_utc
             RANGE BETWEEN to_milliseconds(CAST(500 * param('traffic_window_s') AS BIGINT)) PRECEDING
                       AND to_milliseconds(CAST(500 * param('traffic_window_s') AS BIGINT)) FOLLOWING);

-- Every mark with how often the lake's drives passed it; a mark no drive came near is listed
-- with a reason instead of silently missing from visit_summary.
CREATE OR REPLACE VIEW mark_passes AS
SELECT m.mark_id, m.label, m.lat_deg, m.lon_deg,
       count(v.visit_id) AS n_visits,
       count(v.visit_id) FILTER (WHERE v.reason IS NULL) AS n_usable_visits,
       count(DISTINCT v.drive_id) AS n_drives,
       CASE WHEN count(v.visit_id) = 0 THEN 'no_passes'
            WHEN count(v.visit_id) FILTER (WHERE v.reason IS NULL) = 0 THEN 'no_usable_visit'
       END AS reason
FROM marks m
LEFT JOIN visits v USING (mark_id)
GROUP BY ALL;
