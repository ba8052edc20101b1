-- marts: one row per visit, and the cohort by participant and month.
-- Scan counts are NULL where they were not measured (`scans_missing` says why: no cabin
-- video, head pose not run or failed, or no bounds to measure the zones from); 0 means
-- measured and none.

-- Tracked road users per usable visit (processors/tracks.py): the vehicles seen at any time in
-- the visit's window, and those that crossed the ego's path (went from one side of the view
-- to the other while the ego itself turned less than crossing_max_turn_deg; NULL where
-- motion did not run, so the turn is not known). NULL where objects did not run.
CREATE OR REPLACE VIEW int_visit_tracks AS
WITH ran AS (
    SELECT participant_id, drive_id, motion_missing IS NULL AS motion_ran
    FROM int_processor_missing WHERE objects_missing IS NULL
), t AS (
    SELECT v.visit_id, v.participant_id, v.drive_id, r.motion_ran, t.track_no, t.first_frame,
           t.last_frame, (t.first_side, t.last_side) IN (('left', 'right'), ('right', 'left'))
               AS across
    FROM int_ok_visits v
    JOIN ran r USING (participant_id, drive_id)
    JOIN object_tracks t ON t.participant_id = v.participant_id AND t.drive_id = v.drive_id
     AND t.kind = 'vehicle' AND t.last_frame >= v.start_frame AND t.first_frame <= v.end_frame
), turned AS (
    SELECT t.visit_id, t.track_no, abs(sum(m.yaw_rate_dps) / any_value(d.scene_fps)) AS turn_deg
    FROM t
    JOIN drives d USING (participant_id, drive_id)
    JOIN motion m ON m.participant_id = t.participant_id AND m.drive_id = t.drive_id
     AND m.frame BETWEEN t.first_frame AND t.last_frame
    WHERE t.across
    GROUP BY ALL
), per_visit AS (
    SELECT t.visit_id, count(*) AS unique_vehicles,
           CASE WHEN bool_and(t.motion_ran) THEN
               count(*) FILTER (WHERE t.across AND u.turn_deg < param('crossing_max_turn_deg'))
           END AS crossing_vehicles
    FROM t LEFT JOIN turned u USING (visit_id, track_no)
    GROUP BY ALL
)
SELECT v.visit_id, coalesce(p.unique_vehicles, 0) AS unique_vehicles,
       CASE WHEN r.motion_ran THEN coalesce(p.crossing_vehicles, 0) END AS crossing_vehicles
FROM int_ok_visits v
JOIN ran r USING (participant_id, drive_id)
LEFT JOIN per_visit p USING (visit_id);

-- What the objects say at entry: people tracked ahead (the crossing in front) within
-- pedestrian_entry_window_s of entry, the traffic-light state read most often over the
-- light_state_window_s before entry (NULL where no lamp was read), and whether a halt ended
-- in that window while it read red. NULL where objects did not run or there is no entry.
CREATE OR REPLACE VIEW int_visit_entry_objects AS
WITH e AS (
    SELECT b.visit_id, v.participant_id, v.drive_id, b.entry_frame, d.scene_fps AS fps
    FROM bounds b
    JOIN int_ok_visits v ON v.visit_id = b.visit_id
    JOIN drives d ON d.participant_id = v.participant_id AND d.drive_id = v.drive_id
    JOIN int_processor_missing p ON p.participant_id = v.participant_id
     AND p.drive_id = v.drive_id
    WHERE b.entry_frame IS NOT NULL AND p.objects_missing IS NULL
), people AS (
    SELECT e.visit_id, count(*) AS n
    FROM e JOIN object_tracks t ON t.participant_id = e.participant_id
     AND t.drive_id = e.drive_id AND t.kind = 'person' AND t.side = 'ahead'
     AND t.last_frame >= e.entry_frame - param('pedestrian_entry_window_s') * e.fps
     AND t.first_frame <= e.entry_frame + param('pedestrian_entry_window_s') * e.fps
    GROUP BY ALL
), lamps AS (
    SELECT e.visit_id, o.light_state, count(*) AS n
    FROM e JOIN objects o ON o.participant_id = e.participant_id AND o.drive_id = e.drive_id
     AND o."class" = 'traffic light' AND on_signal_track(o.track_no, o.processor)
     AND o.light_state IN ('red', 'amber', 'green')
     AND o.frame BETWEEN e.entry_frame - param('light_state_window_s') * e.fps AND e.entry_frame
    GROUP BY ALL
), red_frames AS (
    SELECT e.visit_id, min(o.frame) AS first_red, max(o.frame) AS last_red
    FROM e JOIN objects o ON o.participant_id = e.participant_id AND o.drive_id = e.drive_id
     AND o."class" = 'traffic light' AND on_signal_track(o.track_no, o.processor)
     AND o.light_state = 'red'
     AND o.frame <= e.entry_frame
    GROUP BY ALL
)
SELECT e.visit_id, coalesce(pe.n, 0) AS pedestrians_at_entry,
       (SELECT arg_max(l.light_state, l.n) FROM lamps l WHERE l.visit_id = e.visit_id)
           AS light_at_approach,
       EXISTS (SELECT 1 FROM halts h JOIN red_frames r ON r.visit_id = e.visit_id
               WHERE h.participant_id = e.participant_id AND h.drive_id = e.drive_id
                 AND h.end_frame BETWEEN r.first_red AND e.entry_frame
                 AND h.start_frame <= r.last_red) AS halted_at_red
FROM e LEFT JOIN people pe USING (visit_id);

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
       b.signage, b.maneuver, m.osm_control,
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
       vt.unique_vehicles, vt.crossing_vehicles, eo.pedestrians_at_entry,
       eo.light_at_approach, eo.halted_at_red, p.objects_missing,
       coalesce(v.reason, b.reason) AS reason
FROM visits v
LEFT JOIN drives d USING (participant_id, drive_id)
LEFT JOIN marks m USING (mark_id)
LEFT JOIN bounds b USING (visit_id)
LEFT JOIN scans s USING (visit_id)
LEFT JOIN int_visit_tracks vt USING (visit_id)
LEFT JOIN int_visit_entry_objects eo USING (visit_id)
LEFT JOIN int_processor_missing p USING (participant_id, drive_id)
CROSS JOIN LATERAL (  -- the zones are measured from entry: none without bounds
    SELECT coalesce(p.headpose_missing,
                    CASE WHEN b.entry_frame IS NULL THEN 'no bounds' END) AS scans_missing) z;

-- Scanning per visit and zone (approach, inside, near_entry; see int_visit_zones): how many
-- scans peaked there and to which side, the widest each side and either side (NULL where
-- there was none),
-- when the first began relative to entry (s, negative before), the time spent looking beyond
-- +-scan_yaw_threshold_deg, and the share of the zone's cabin frames with a head pose. Every
-- visit has three rows. The metrics are NULL, not 0, where they were not measured, and
-- `metrics_missing` says why: the visit is unusable, head pose did not run (or there is no
-- cabin), the bounds' reason where there is no entry, no exit bounds the inside zone, or the pose covers less than
-- scan_min_pose_coverage of it.
CREATE OR REPLACE VIEW visit_scan_metrics AS
WITH s AS (
    SELECT z.visit_id, z.zone, count(*) AS n, count(*) FILTER (WHERE s.direction = 'left') AS n_left,
           count(*) FILTER (WHERE s.direction = 'right') AS n_right,
           max(abs(s.peak_yaw_deg)) FILTER (WHERE s.direction = 'left') AS max_left_deg,
           max(abs(s.peak_yaw_deg)) FILTER (WHERE s.direction = 'right') AS max_right_deg,
           min(epoch(s.start_ts_utc) - epoch(z.entry_ts_utc)) AS first_scan_s
    FROM int_visit_zones z
    JOIN visit_scans s ON s.visit_id = z.visit_id
     AND CASE z.zone WHEN 'approach' THEN s.in_approach WHEN 'inside' THEN s.in_bounds
                     ELSE s.near_entry END
    GROUP BY ALL
), cells AS (
    SELECT v.participant_id, d.drive_date, v.drive_id, v.visit_id, v.mark_id, b.signage,
           b.maneuver, zn.zone, z.start_ts_utc AS zone_start_ts_utc,
           z.end_ts_utc AS zone_end_ts_utc, p.cabin_frames,
           CASE WHEN m.headpose_missing IS NULL AND p.cabin_frames > 0
                THEN p.pose_frames / p.cabin_frames END AS pose_coverage,
           p.beyond_frames / p.cabin_fps AS beyond_s,
           coalesce(v.reason, m.headpose_missing,
                    CASE WHEN b.entry_frame IS NULL THEN coalesce(b.reason, 'no bounds') END,
                    CASE WHEN z.end_ts_utc IS NULL THEN 'no exit' END,
                    CASE WHEN coalesce(p.cabin_frames, 0) = 0 THEN 'no cabin frames in zone' END,
                    CASE WHEN p.pose_frames < param('scan_min_pose_coverage') * p.cabin_frames
                         THEN 'pose coverage below scan_min_pose_coverage' END)
               AS metrics_missing
    FROM visits v
    CROSS JOIN (VALUES ('approach'), ('inside'), ('near_entry')) zn(zone)
    LEFT JOIN drives d ON d.participant_id = v.participant_id AND d.drive_id = v.drive_id
    LEFT JOIN bounds b ON b.visit_id = v.visit_id
    LEFT JOIN int_processor_missing m ON m.participant_id = v.participant_id
     AND m.drive_id = v.drive_id
    LEFT JOIN int_visit_zones z ON z.visit_id = v.visit_id AND z.zone = zn.zone
    LEFT JOIN int_zone_pose p ON p.visit_id = v.visit_id AND p.zone = zn.zone
)
SELECT c.* EXCLUDE (beyond_s, metrics_missing),
       CASE WHEN c.metrics_missing IS NULL THEN coalesce(s.n, 0) END AS scans,
       CASE WHEN c.metrics_missing IS NULL THEN coalesce(s.n_left, 0) END AS scans_left,
       CASE WHEN c.metrics_missing IS NULL THEN coalesce(s.n_right, 0) END AS scans_right,
       CASE WHEN c.metrics_missing IS NULL THEN s.max_left_deg END AS max_left_deg,
       CASE WHEN c.metrics_missing IS NULL THEN s.max_right_deg END AS max_right_deg,
       CASE WHEN c.metrics_missing IS NULL THEN greatest(s.max_left_deg, s.max_right_deg) END
           AS max_deg,
       CASE WHEN c.metrics_missing IS NULL THEN s.first_scan_s END AS first_scan_s,
       CASE WHEN c.metrics_missing IS NULL THEN c.beyond_s END AS beyond_threshold_s,
       c.metrics_missing
FROM cells c LEFT JOIN s USING (visit_id, zone);

CREATE OR REPLACE VIEW participant_month AS
SELECT participant_id, p.group_label, strftime(drive_date, '%Y-%m') AS month, signage, maneuver,
       count(*) AS visits,
       count(*) FILTER (WHERE entry_frame IS NOT NULL) AS visits_with_bounds,
       avg(scans_approach) FILTER (WHERE entry_frame IS NOT NULL) AS scans_approach_per_visit,
       avg(scans_inside) FILTER (WHERE entry_frame IS NOT NULL) AS scans_inside_per_visit,
       avg(max_yaw_near_entry_deg) AS mean_max_yaw_near_entry_deg
FROM visit_summary
LEFT JOIN participants p USING (participant_id)
GROUP BY ALL;

-- Traffic around each visit [4.4]: vehicle boxes (car, bus, truck, motorcycle) per processed
-- scene frame of the window, those seen side-on (width >= cross_traffic_min_aspect x height)
-- as cross traffic, and both as moving averages over traffic_window_s of the drive clock.
-- Where the detector ran on every Nth frame only those frames are averaged. Beside them, the
-- visit's tracked vehicles: how many were seen and how many crossed the ego's path
-- (int_visit_tracks), the same on every frame row of the visit.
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
       avg(n_vehicles) OVER w AS vehicles_avg, avg(n_cross) OVER w AS cross_traffic_avg,
       t.unique_vehicles, t.crossing_vehicles
FROM per_frame LEFT JOIN int_visit_tracks t USING (visit_id)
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
