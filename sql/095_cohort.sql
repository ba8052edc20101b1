-- cohort marts: scanning rates per participant, beside the participant's group, over every
-- drive in the lake (live views over visit_scan_metrics). A rate is a mean over the visits
-- whose metrics were measured; `visits_measured` says how many stand behind it, `visits` how
-- many there were. `all` in month, signage or maneuver: the rate over every value of it.

-- Each participant's rates per zone, over the whole lake and per month, by signage and by
-- maneuver (and both together over the whole lake). A maximum (`mean_max_*_deg`) is averaged
-- over the visits that had a scan on that side.
CREATE OR REPLACE VIEW int_scan_cells AS
WITH v AS (
    SELECT *, strftime(drive_date, '%Y-%m') AS month_k,
           coalesce(signage, 'unknown') AS signage_k, coalesce(maneuver, 'unknown') AS maneuver_k
    FROM visit_scan_metrics
)
SELECT participant_id, zone,
       CASE WHEN grouping(month_k) = 1 THEN 'all' ELSE month_k END AS month,
       CASE WHEN grouping(signage_k) = 1 THEN 'all' ELSE signage_k END AS signage,
       CASE WHEN grouping(maneuver_k) = 1 THEN 'all' ELSE maneuver_k END AS maneuver,
       count(*) AS visits, count(scans) AS visits_measured,
       avg(scans) AS scans_per_visit,
       avg(scans_left) AS left_scans_per_visit,
       avg(scans_right) AS right_scans_per_visit,
       avg(CAST(scans > 0 AS INTEGER)) AS share_with_scan,
       avg(max_deg) AS mean_max_deg,
       avg(max_left_deg) AS mean_max_left_deg,
       avg(max_right_deg) AS mean_max_right_deg,
       avg(first_scan_s) AS mean_first_scan_s,
       avg(beyond_threshold_s) AS mean_beyond_threshold_s,
       avg(pose_coverage) AS mean_pose_coverage
FROM v
GROUP BY GROUPING SETS (
    (participant_id, zone), (participant_id, zone, signage_k), (participant_id, zone, maneuver_k),
    (participant_id, zone, signage_k, maneuver_k),
    (participant_id, zone, month_k), (participant_id, zone, month_k, signage_k),
    (participant_id, zone, month_k, maneuver_k));

CREATE OR REPLACE VIEW participant_scan_summary AS
SELECT c.participant_id, p.group_label, p.field_loss_side, c.* EXCLUDE (participant_id, month)
FROM int_scan_cells c
LEFT JOIN participants p USING (participant_id)
WHERE c.month = 'all';

CREATE OR REPLACE VIEW participant_month_scans AS
SELECT c.participant_id, p.group_label, p.field_loss_side, c.* EXCLUDE (participant_id)
FROM int_scan_cells c
LEFT JOIN participants p USING (participant_id)
WHERE c.month != 'all';
