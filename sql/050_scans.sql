-- head scans [4.6] and the scans of each visit by zone.

-- A scan: |yaw| beyond scan_yaw_threshold_deg on >= scan_min_frames consecutive cabin frames
-- (at reference_fps: 5 at 30 fps are 3 at 15) on one side, until it returns inside the
-- threshold. A compound scan (the head moves away again before coming back) is one scan whose
-- magnitude is its peak. A return must last as a scan must: fewer than
-- scan_min_return_frames measured back inside the threshold, between two stretches beyond it
-- on the same side, do not end the scan (a misread of a head turned 50 deg away as 11 deg on
-- three frames split one scan in two). Cabin frames without a pose (no row, or a NULL yaw) do
-- not end a scan: the scan runs on across them, and `unmeasured_frames` counts them with
-- `peak_unmeasured` true, since its true peak may lie there (the peak given is the largest
-- measured). Drives without head pose have no scans.
CREATE OR REPLACE VIEW head_scans AS
WITH c AS (
    SELECT c.participant_id, c.drive_id, c.frame, c.ts_utc, h.yaw_deg, d.cabin_fps,
           CASE WHEN h.yaw_deg > param('scan_yaw_threshold_deg') THEN 1
                WHEN h.yaw_deg < -param('scan_yaw_threshold_deg') THEN -1
                WHEN h.yaw_deg IS NOT NULL THEN 0 END AS side
    FROM frames c
    JOIN drives d ON d.participant_id = c.participant_id AND d.drive_id = c.drive_id
    LEFT JOIN headpose h ON h.participant_id = c.participant_id AND h.drive_id = c.drive_id
     AND h.frame = c.frame
    WHERE c.camera = 'cabin'
      AND EXISTS (SELECT 1 FROM headpose x
                  WHERE x.participant_id = c.participant_id AND x.drive_id = c.drive_id)
), beside AS (  -- the side beyond the threshold just before and after each frame, and the
                --  stretch since the last frame beyond it (`apart`)
    SELECT *,
           last_value(CASE WHEN side <> 0 THEN side END IGNORE NULLS) OVER before AS side_before,
           first_value(CASE WHEN side <> 0 THEN side END IGNORE NULLS) OVER after AS side_after,
           sum((side <> 0)::INT) OVER (PARTITION BY participant_id, drive_id ORDER BY frame
                                       ROWS UNBOUNDED PRECEDING) AS apart
    FROM c
    WINDOW before AS (PARTITION BY participant_id, drive_id ORDER BY frame
                      ROWS BETWEEN UNBOUNDED PRECEDING AND 1 PRECEDING),
           after AS (PARTITION BY participant_id, drive_id ORDER BY frame
                     ROWS BETWEEN 1 FOLLOWING AND UNBOUNDED FOLLOWING)
), bridged AS (  -- a return measured inside on too few frames stays in the scan
    SELECT * REPLACE (CASE WHEN side = 0 AND side_before = side_after
                            AND reference_frames(count(*) FILTER (WHERE side = 0) OVER (
                                    PARTITION BY participant_id, drive_id, apart), cabin_fps)
                                < param('scan_min_return_frames')
                           THEN side_before ELSE side END AS side)
    FROM beside
), sided AS (  -- each side's frames: beyond it, or unmeasured
    SELECT b.*, s.scan_side
    FROM bridged b JOIN (VALUES (1), (-1)) s(scan_side) ON b.side = s.scan_side OR b.side IS NULL
), runs AS (
    SELECT *, frame - row_number() OVER (PARTITION BY participant_id, drive_id, scan_side
                                         ORDER BY frame) AS island
    FROM sided
), scans AS (
    SELECT participant_id, drive_id, scan_side AS side,
           min(frame) FILTER (WHERE side IS NOT NULL) AS start_frame,
           max(frame) FILTER (WHERE side IS NOT NULL) AS end_frame,
           min(ts_utc) FILTER (WHERE side IS NOT NULL) AS start_ts_utc,
           max(ts_utc) FILTER (WHERE side IS NOT NULL) AS end_ts_utc,
           arg_max(frame, abs(yaw_deg)) AS peak_frame, arg_max(ts_utc, abs(yaw_deg)) AS peak_ts_utc,
           arg_max(yaw_deg, abs(yaw_deg)) AS peak_yaw_deg,
           count(*) FILTER (WHERE side IS NOT NULL) AS n_frames,
           count(*) FILTER (WHERE side IS NULL) AS unmeasured_frames
    FROM runs GROUP BY participant_id, drive_id, scan_side, island
    HAVING reference_frames(count(*) FILTER (WHERE side IS NOT NULL), any_value(cabin_fps))
           >= param('scan_min_frames')
)
SELECT participant_id, drive_id,
       row_number() OVER (PARTITION BY participant_id, drive_id ORDER BY start_frame) AS scan_id,
       CASE WHEN side > 0 THEN 'left' ELSE 'right' END AS direction,
       start_frame, peak_frame, end_frame, start_ts_utc, peak_ts_utc, end_ts_utc,
       peak_yaw_deg, epoch(end_ts_utc) - epoch(start_ts_utc) AS duration_s,
       n_frames, unmeasured_frames, unmeasured_frames > 0 AS peak_unmeasured
FROM scans;

-- Scans around each visit's entry, by the scan's peak: in the approach zone (approach_zone_m
-- of travel before entry), inside the bounds (entry..exit), within +-entry_window_s of entry.
CREATE OR REPLACE VIEW visit_scans AS
WITH probes AS (
    SELECT *, epoch(peak_ts_utc) AS target FROM head_scans
), peaks AS (
    SELECT * EXCLUDE (target, at_frame, at_ts_utc, at_dist_m), at_dist_m AS peak_dist_m
    FROM odometer_at_or_before('probes', true) WHERE at_dist_m IS NOT NULL
), zoned AS (
    SELECT b.visit_id, p.scan_id, p.direction, p.peak_yaw_deg, p.duration_s, p.start_ts_utc,
           p.peak_ts_utc, p.peak_unmeasured,
           p.peak_dist_m >= b.entry_dist_m - param('approach_zone_m')
               AND p.peak_dist_m < b.entry_dist_m AS in_approach,
           p.peak_ts_utc BETWEEN b.entry_ts_utc AND b.exit_ts_utc AS in_bounds,
           abs(epoch(p.peak_ts_utc) - epoch(b.entry_ts_utc)) <= param('entry_window_s') AS near_entry
    FROM bounds b
    JOIN peaks p ON p.participant_id = b.participant_id AND p.drive_id = b.drive_id
    WHERE b.entry_frame IS NOT NULL
)
SELECT * FROM zoned WHERE in_approach OR in_bounds OR near_entry;

-- The three zones of each visit with an entry, as windows of the drive clock: approach (from
-- the first frame within approach_zone_m of travel before entry, the drive's first frame where
-- it started nearer, to entry), inside (entry to exit; NULL end without an exit) and near
-- entry (+-entry_window_s). Zones are where visit_scans puts a scan's peak.
CREATE OR REPLACE VIEW int_visit_zones AS
WITH b AS (
    SELECT visit_id, participant_id, drive_id, entry_ts_utc, exit_ts_utc,
           entry_dist_m - param('approach_zone_m') AS target_m
    FROM bounds WHERE entry_frame IS NOT NULL
), approach AS (
    FROM odometer_at_or_past('b')
), window_s AS (
    SELECT to_milliseconds(CAST(1000 * param('entry_window_s') AS BIGINT)) AS half
)
SELECT visit_id, participant_id, drive_id, 'approach' AS zone, at_ts_utc AS start_ts_utc,
       entry_ts_utc AS end_ts_utc, entry_ts_utc
FROM approach
UNION ALL
SELECT visit_id, participant_id, drive_id, 'inside', entry_ts_utc, exit_ts_utc, entry_ts_utc
FROM b
UNION ALL
SELECT visit_id, participant_id, drive_id, 'near_entry', entry_ts_utc - w.half,
       entry_ts_utc + w.half, entry_ts_utc
FROM b CROSS JOIN window_s w;

-- Head pose over each zone: its cabin frames, those with a yaw (any pose_source), and those
-- looking beyond +-scan_yaw_threshold_deg, with the cabin's frame rate to turn them into time.
CREATE OR REPLACE VIEW int_zone_pose AS
SELECT z.visit_id, z.zone, count(c.frame) AS cabin_frames, count(h.yaw_deg) AS pose_frames,
       count(*) FILTER (WHERE abs(h.yaw_deg) > param('scan_yaw_threshold_deg')) AS beyond_frames,
       any_value(d.cabin_fps) AS cabin_fps
FROM int_visit_zones z
JOIN drives d USING (participant_id, drive_id)
LEFT JOIN frames c ON c.participant_id = z.participant_id AND c.drive_id = z.drive_id
 AND c.camera = 'cabin' AND c.ts_utc BETWEEN z.start_ts_utc AND z.end_ts_utc
LEFT JOIN headpose h ON h.participant_id = c.participant_id AND h.drive_id = c.drive_id
 AND h.frame = c.frame
GROUP BY z.visit_id, z.zone;
