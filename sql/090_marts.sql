-- marts: one row per visit, and the cohort by participant and month.

CREATE OR REPLACE VIEW visit_summary AS
SELECT v.participant_id, d.drive_date, v.drive_id, v.visit_id, v.mark_id, m.label AS mark_label,
       b.signage, b.maneuver,
       b.entry_frame, b.entry_ts_utc, b.entry_dist_m, b.entry_rule,
       b.exit_frame, b.exit_ts_utc, b.exit_dist_m, b.exit_rule,
       epoch(b.exit_ts_utc) - epoch(b.entry_ts_utc) AS time_inside_s,
       b.exit_dist_m - b.entry_dist_m AS dist_inside_m,
       (SELECT count(*) FROM halts h WHERE h.participant_id = v.participant_id
          AND h.drive_id = v.drive_id AND h.end_frame >= v.start_frame
          AND h.start_frame <= v.end_frame) AS n_halts,
       count(s.scan_id) FILTER (WHERE s.in_approach) AS scans_approach,
       count(s.scan_id) FILTER (WHERE s.in_bounds) AS scans_inside,
       count(s.scan_id) FILTER (WHERE s.near_entry) AS scans_near_entry,
       max(abs(s.peak_yaw_deg)) FILTER (WHERE s.in_approach) AS max_yaw_approach_deg,
       max(abs(s.peak_yaw_deg)) FILTER (WHERE s.in_bounds) AS max_yaw_inside_deg,
       max(abs(s.peak_yaw_deg)) FILTER (WHERE s.near_entry) AS max_yaw_near_entry_deg,
       coalesce(v.reason, b.reason) AS reason
FROM visits v
LEFT JOIN drives d USING (participant_id, drive_id)
LEFT JOIN marks m USING (mark_id)
LEFT JOIN bounds b USING (visit_id)
LEFT JOIN visit_scans s USING (visit_id)
GROUP BY ALL;

CREATE OR REPLACE VIEW participant_month AS
SELECT participant_id, strftime(drive_date, '%Y-%m') AS month, signage, maneuver,
       count(*) AS visits,
       count(*) FILTER (WHERE entry_frame IS NOT NULL) AS visits_with_bounds,
       avg(scans_approach) FILTER (WHERE entry_frame IS NOT NULL) AS scans_approach_per_visit,
       avg(scans_inside) FILTER (WHERE entry_frame IS NOT NULL) AS scans_inside_per_visit,
       avg(max_yaw_near_entry_deg) AS mean_max_yaw_near_entry_deg
FROM visit_summary
GROUP BY ALL;
