-- bounds: entry and exit of each visit by the hierarchical rules of the paper's section 4.5,
-- with the rule that decided each. Distances become frames through the scene odometer
-- (as-of joins: the first frame at or past a distance).
--
-- stop sign      entry: the sign leaves the view          exit: turn end, else entry + 30 m
-- traffic light  entry: the stop-line crossing or the first movement after a halt near the
--                line, whichever is later; without a line, 15 m before passing a single
--                array, or the density minimum between the first two peaks of several
--                exit: turn end, else 15 m after passing a single array, 2.5 m after the last
-- none           entry: turn start                        exit: turn end
--                going straight: no bounds (reason none_straight)
-- Several light arrays (density peaks): entry at the density's minimum between the first two
-- peaks (the near array passed), exit 2.5 m after the last array.

-- The frame after which no qualifying traffic light is seen (the vehicle passed the last array).
CREATE OR REPLACE VIEW int_light_pass AS
SELECT visit_id, max(frame) + max(every_n_frames) AS pass_frame
FROM int_sign_detections WHERE "class" = 'traffic light'
GROUP BY visit_id;

-- Traffic-light density [4.4]: the largest qualifying light box (area) on each processed frame
-- from the first to the last light seen (0 where none), smoothed by a centred mean over
-- +-light_density_smooth_frames frames, and at least the detection passes either side.
-- `reference_frame` is the frame at reference_fps (the frame counts' rate), so the windows here
-- and below span the same time at any frame rate.
CREATE OR REPLACE VIEW int_light_density AS
WITH span AS (
    SELECT s.visit_id, min(s.frame) AS first_frame, max(s.frame) AS last_frame,
           max(s.every_n_frames) AS step,
           reference_frames(1.0, any_value(d.scene_fps)) AS frame_scale
    FROM int_sign_detections s
    JOIN int_ok_visits v USING (visit_id)
    JOIN drives d ON d.participant_id = v.participant_id AND d.drive_id = v.drive_id
    WHERE s."class" = 'traffic light' GROUP BY s.visit_id
), grid AS (
    SELECT visit_id, frame_scale,
           greatest(param('light_density_smooth_frames'), step * frame_scale) AS smooth_frames,
           unnest(range(first_frame, last_frame + 1, step)) AS frame
    FROM span
), largest AS (
    SELECT visit_id, frame, max(area_px) AS area_px
    FROM int_sign_detections WHERE "class" = 'traffic light' GROUP BY ALL
)
SELECT g.visit_id, g.frame, g.frame * g.frame_scale AS reference_frame,
       coalesce(l.area_px, 0) AS area_px,
       avg(coalesce(l.area_px, 0)) OVER (
           PARTITION BY g.visit_id ORDER BY g.frame * g.frame_scale
           RANGE BETWEEN g.smooth_frames PRECEDING AND g.smooth_frames FOLLOWING) AS density_px
FROM grid g LEFT JOIN largest l USING (visit_id, frame);

-- Arrays = peaks of the density: the highest point within +-light_peak_separation_frames and
-- at least light_peak_min_share of the visit's highest (a plateau counts once, at its start).
-- Peaks less than light_array_separation_m of travel apart are one array (a box flickering
-- while the car waits at the line), and so are neighbours whose valley stays above
-- light_valley_max_share of the lower peak. With several arrays, the near one is passed at
-- the density's minimum between the first two.
CREATE OR REPLACE VIEW int_light_arrays AS
WITH d AS (
    SELECT *,
           max(density_px) OVER (PARTITION BY visit_id ORDER BY reference_frame
               RANGE BETWEEN param('light_peak_separation_frames') PRECEDING
                         AND param('light_peak_separation_frames') FOLLOWING) AS local_max_px,
           max(density_px) OVER (PARTITION BY visit_id) AS visit_max_px,
           lag(density_px) OVER (PARTITION BY visit_id ORDER BY frame) AS previous_px
    FROM int_light_density
), peak_frames AS (
    SELECT v.participant_id, v.drive_id, d.visit_id, d.frame AS target_frame, d.density_px
    FROM d
    JOIN int_ok_visits v USING (visit_id)
    WHERE d.density_px > 0 AND d.density_px = d.local_max_px
      AND d.density_px >= param('light_peak_min_share') * d.visit_max_px
      AND (d.previous_px IS NULL OR d.previous_px < d.density_px)
), candidates AS (
    SELECT visit_id, target_frame AS frame, density_px, at_dist_m AS dist_m
    FROM odometer_at_frame('peak_frames') WHERE at_dist_m IS NOT NULL
), by_distance AS (
    SELECT *, sum(CASE WHEN gap_m IS NULL OR gap_m >= param('light_array_separation_m')
                       THEN 1 ELSE 0 END) OVER (PARTITION BY visit_id ORDER BY frame) AS group_no
    FROM (SELECT *, dist_m - lag(dist_m) OVER (PARTITION BY visit_id ORDER BY frame) AS gap_m
          FROM candidates)
), groups AS (
    SELECT visit_id, group_no, arg_max(frame, density_px) AS frame, max(density_px) AS peak_px
    FROM by_distance GROUP BY ALL
), neighbours AS (
    SELECT *, lag(frame) OVER w AS previous_frame, lag(peak_px) OVER w AS previous_peak_px
    FROM groups
    WINDOW w AS (PARTITION BY visit_id ORDER BY frame)
), valleys AS (
    SELECT n.*,
           (SELECT min(x.density_px) FROM int_light_density x
            WHERE x.visit_id = n.visit_id
              AND x.frame BETWEEN n.previous_frame AND n.frame) AS valley_px
    FROM neighbours n
), arrays AS (
    SELECT visit_id, frame, peak_px,
           sum(CASE WHEN previous_frame IS NULL
                         OR valley_px <= param('light_valley_max_share')
                                         * least(peak_px, previous_peak_px)
                    THEN 1 ELSE 0 END) OVER (PARTITION BY visit_id ORDER BY frame) AS array_no
    FROM valleys
), peaks AS (
    SELECT visit_id, array_no, arg_max(frame, peak_px) AS frame FROM arrays GROUP BY ALL
), firsts AS (
    SELECT visit_id, count(*) AS n_arrays,
           min(frame) FILTER (WHERE array_no = 1) AS first_peak_frame,
           min(frame) FILTER (WHERE array_no = 2) AS second_peak_frame
    FROM peaks GROUP BY visit_id
)
SELECT f.*,
       (SELECT arg_min(d.frame, d.density_px) FROM int_light_density d
        WHERE d.visit_id = f.visit_id
          AND d.frame BETWEEN f.first_peak_frame AND f.second_peak_frame) AS near_pass_frame
FROM firsts f;

-- The first movement after a halt near the visit's stop line.
CREATE OR REPLACE VIEW int_halt_release AS
SELECT v.visit_id, max(h.end_frame) + 1 AS release_frame
FROM int_ok_visits v
JOIN visit_stopline s USING (visit_id)
JOIN halts h ON h.participant_id = v.participant_id AND h.drive_id = v.drive_id
 AND h.end_frame BETWEEN v.start_frame AND v.end_frame
 AND abs(h.dist_m - s.crossing_dist_m) <= param('halt_near_line_m')
GROUP BY v.visit_id;

-- What the rules of a visit need but did not get: the signage (objects), the manoeuvre
-- (motion) and, at a traffic light, the stop line. Where anything is missing the bounds are
-- NULL with the reason, never taken from a lower rule.
CREATE OR REPLACE VIEW int_evidence_missing AS
SELECT v.visit_id,
       coalesce(g.missing, m.missing,
                CASE WHEN g.signage = 'traffic_light' THEN p.stoplines_missing END) AS missing
FROM int_ok_visits v
LEFT JOIN visit_signage g USING (visit_id)
LEFT JOIN visit_maneuver m USING (visit_id)
LEFT JOIN int_processor_missing p USING (participant_id, drive_id);

-- The bounds read as the rule matrix above: one CTE per rule, each naming the visits it applies
-- to and the frame it gives (or the distance, turned into a frame by one odometer lookup).
-- Within entry, and within exit, the first rule that applies decides, even where its evidence
-- then gives no frame (the visit gets a reason instead of a lower rule's answer).
CREATE OR REPLACE VIEW bounds AS
WITH joined AS (
    SELECT v.participant_id, v.drive_id, v.visit_id, g.signage AS shown_signage,
           CASE WHEN e.missing IS NULL THEN g.signage END AS signage, m.maneuver,
           m.turn_start_frame, m.turn_end_frame, s.crossing_frame, r.release_frame,
           lp.pass_frame AS target_frame, g.stop_sign_out_of_view_frame,
           coalesce(la.n_arrays, 1) AS n_arrays, la.near_pass_frame, e.missing
    FROM int_ok_visits v
    JOIN int_evidence_missing e USING (visit_id)
    LEFT JOIN visit_signage g USING (visit_id)
    LEFT JOIN visit_maneuver m USING (visit_id)
    LEFT JOIN visit_stopline s USING (visit_id)
    LEFT JOIN int_halt_release r USING (visit_id)
    LEFT JOIN int_light_pass lp USING (visit_id)
    LEFT JOIN int_light_arrays la USING (visit_id)
), ev AS MATERIALIZED (  -- with the odometer where the last light array is passed
    SELECT * EXCLUDE (target_frame, at_frame, at_ts_utc, at_dist_m),
           target_frame AS pass_frame, at_dist_m AS pass_dist_m
    FROM odometer_at_frame('joined')
),
-- entry rules, in the order they are tried
entry_stop_sign AS (
    SELECT visit_id, 1 AS priority, 'stop_sign_out_of_view' AS rule,
           stop_sign_out_of_view_frame AS frame, NULL::DOUBLE AS target_m
    FROM ev WHERE signage = 'stop_sign'
), entry_stop_line AS (  -- the crossing, or the first movement after a halt near the line
    SELECT visit_id, 2 AS priority,
           CASE WHEN release_frame > crossing_frame THEN 'movement_after_halt'
                ELSE 'stop_line_crossing' END AS rule,
           greatest(crossing_frame, coalesce(release_frame, crossing_frame)) AS frame,
           NULL::DOUBLE AS target_m
    FROM ev WHERE signage = 'traffic_light' AND crossing_frame IS NOT NULL
), entry_multi_array AS (
    SELECT visit_id, 3 AS priority, 'multi_array_density_minimum' AS rule,
           near_pass_frame AS frame, NULL::DOUBLE AS target_m
    FROM ev WHERE signage = 'traffic_light' AND n_arrays > 1 AND near_pass_frame IS NOT NULL
), entry_single_array AS (
    SELECT visit_id, 4 AS priority, 'single_array_minus_15m' AS rule, NULL::BIGINT AS frame,
           pass_dist_m - param('light_single_entry_before_m') AS target_m
    FROM ev WHERE signage = 'traffic_light' AND pass_frame IS NOT NULL
), entry_turn AS (
    SELECT visit_id, 5 AS priority, 'turn_start' AS rule, turn_start_frame AS frame,
           NULL::DOUBLE AS target_m
    FROM ev WHERE signage = 'none' AND maneuver IN ('left', 'right')
), entry_choice AS (
    SELECT c.*, v.participant_id, v.drive_id
    FROM (FROM entry_stop_sign UNION ALL FROM entry_stop_line UNION ALL FROM entry_multi_array
          UNION ALL FROM entry_single_array UNION ALL FROM entry_turn) c
    JOIN ev v USING (visit_id)
    QUALIFY row_number() OVER (PARTITION BY c.visit_id ORDER BY c.priority) = 1
), entry_frames AS (
    SELECT participant_id, drive_id, visit_id, rule, coalesce(frame, at_frame) AS target_frame
    FROM odometer_at_or_past('entry_choice')
), entry AS MATERIALIZED (
    SELECT visit_id, rule AS entry_rule, target_frame AS entry_frame, at_ts_utc AS entry_ts_utc,
           at_dist_m AS entry_dist_m
    FROM odometer_at_frame('entry_frames')
), entered AS MATERIALIZED (
    SELECT * FROM ev JOIN entry USING (visit_id) WHERE entry_frame IS NOT NULL
),
-- exit rules, in the order they are tried, for visits with an entry
exit_turn_end AS (
    SELECT visit_id, 1 AS priority, 'turn_end' AS rule, turn_end_frame AS frame,
           NULL::DOUBLE AS target_m
    FROM entered WHERE maneuver IN ('left', 'right') AND turn_end_frame > entry_frame
), exit_stop_sign AS (
    SELECT visit_id, 2 AS priority, 'entry_plus_30m' AS rule, NULL::BIGINT AS frame,
           entry_dist_m + param('stop_sign_exit_after_entry_m') AS target_m
    FROM entered WHERE signage = 'stop_sign'
), exit_multi_array AS (
    SELECT visit_id, 3 AS priority, 'last_array_plus_2_5m' AS rule, NULL::BIGINT AS frame,
           pass_dist_m + param('light_multi_exit_after_m') AS target_m
    FROM entered WHERE signage = 'traffic_light' AND pass_dist_m IS NOT NULL AND n_arrays > 1
), exit_single_array AS (
    SELECT visit_id, 4 AS priority, 'single_array_plus_15m' AS rule, NULL::BIGINT AS frame,
           pass_dist_m + param('light_single_exit_after_m') AS target_m
    FROM entered WHERE signage = 'traffic_light' AND pass_dist_m IS NOT NULL
), exit_choice AS (
    SELECT c.*, v.participant_id, v.drive_id
    FROM (FROM exit_turn_end UNION ALL FROM exit_stop_sign UNION ALL FROM exit_multi_array
          UNION ALL FROM exit_single_array) c
    JOIN ev v USING (visit_id)
    QUALIFY row_number() OVER (PARTITION BY c.visit_id ORDER BY c.priority) = 1
), exit_frames AS (
    SELECT participant_id, drive_id, visit_id, rule, coalesce(frame, at_frame) AS target_frame
    FROM odometer_at_or_past('exit_choice')
), exits AS (
    SELECT visit_id, rule AS exit_rule, target_frame AS exit_frame, at_ts_utc AS exit_ts_utc,
           at_dist_m AS exit_dist_m
    FROM odometer_at_frame('exit_frames')
)
SELECT v.participant_id, v.drive_id, v.visit_id, v.shown_signage AS signage, v.maneuver,
       n.entry_frame, n.entry_ts_utc, n.entry_dist_m, n.entry_rule,
       x.exit_frame, x.exit_ts_utc, x.exit_dist_m, x.exit_rule,
       CASE
           WHEN v.missing IS NOT NULL THEN v.missing
           WHEN v.signage = 'none' AND v.maneuver = 'straight' THEN 'none_straight'
           WHEN n.entry_frame IS NULL AND v.signage = 'traffic_light'
               THEN 'no stop line and no light passing'
           WHEN n.entry_frame IS NULL THEN 'no entry evidence'
           WHEN x.exit_frame IS NULL THEN 'no exit evidence'
           WHEN x.exit_frame < n.entry_frame THEN 'exit before entry'
       END AS reason
FROM ev v
LEFT JOIN entry n USING (visit_id)
LEFT JOIN exits x USING (visit_id);
