-- evidence per visit: halts, the associated stop-line crossing and turn, signage detections.
-- Reads the processor tables; a visit whose processors have not run gets NULL evidence and a
-- `missing` note, never an error.

-- Per drive with scene frames, why each processor's evidence is absent (NULL where it is there): never run,
-- failed on every try, or no video for it (a drive without a cabin camera).
CREATE OR REPLACE VIEW int_processor_missing AS
WITH last AS (
    SELECT participant_id, drive_id, step,
           bool_or(status = 'ok') AS ever_ok,
           arg_max(status, started_utc) AS status, arg_max(message, started_utc) AS message
    FROM runs
    WHERE drive_id IS NOT NULL AND step IN ('stoplines', 'motion', 'objects', 'headpose')
    GROUP BY ALL
), state AS (
    SELECT d.participant_id, d.drive_id, s.step,
           CASE WHEN l.ever_ok THEN NULL
                WHEN l.status = 'no_input' THEN s.step || ': ' || l.message
                WHEN l.status = 'failed' THEN s.step || ' failed'
                ELSE s.step || ' not run' END AS missing
    FROM stg_drive_keys d
    CROSS JOIN (VALUES ('stoplines'), ('motion'), ('objects'), ('headpose')) s(step)
    LEFT JOIN last l ON l.participant_id = d.participant_id AND l.drive_id = d.drive_id
     AND l.step = s.step
)
SELECT participant_id, drive_id,
       max(missing) FILTER (WHERE step = 'stoplines') AS stoplines_missing,
       max(missing) FILTER (WHERE step = 'motion') AS motion_missing,
       max(missing) FILTER (WHERE step = 'objects') AS objects_missing,
       max(missing) FILTER (WHERE step = 'headpose') AS headpose_missing
FROM state GROUP BY ALL;

-- A count of frames of a drive recorded at `fps`, as frames at reference_fps (the rate the
-- `_frames` parameters are given at); a drive without a known rate is taken at that rate.
CREATE OR REPLACE MACRO reference_frames(n_frames, fps) AS
    n_frames * param('reference_fps') / coalesce(fps, param('reference_fps'));

-- Whether a traffic-light box is a signal head's: on a track the tracker followed across
-- detection passes (objects from version 13 track lights, `object_tracks` kind 'signal'). A
-- near building's window grid gives light boxes that jump from window to window and hold no
-- track. Rows of earlier versions (or written by hand) carry no light tracks: every box counts,
-- the paper's rule.
CREATE OR REPLACE MACRO on_signal_track(track_no, processor) AS
    track_no IS NOT NULL
    OR coalesce(try_cast(split_part(processor, ':', 2) AS INTEGER), 0) < 13;

-- Halts: runs of still scene frames lasting >= halt_min_s. Where motion ran, a frame is still
-- when M2 (scaled to reference_height_px, and to a frame interval at reference_fps: M2 is the
-- image's motion from one frame to the next, twice as far at 15 fps as at 30 for one speed)
-- is at most halt_max_m2_px and the overlay speed,
-- which trails a stop by up to a second or two, is at most halt_speed_slack_mps; without
-- motion, when the overlay speed is at most halt_max_speed_mps.
CREATE OR REPLACE VIEW halts AS
WITH f AS (
    SELECT fr.participant_id, fr.drive_id, fr.frame, fr.ts_utc, fr.dist_m,
           CASE WHEN mo.m2_smooth_px IS NULL THEN fr.speed_mps <= param('halt_max_speed_mps')
                ELSE mo.m2_smooth_px / reference_frames(1.0, d.scene_fps)
                         * param('reference_height_px') / d.scene_height_px
                         <= param('halt_max_m2_px')
                     AND coalesce(fr.speed_mps <= param('halt_speed_slack_mps'), true)
           END AS still
    FROM frames fr
    JOIN drives d USING (participant_id, drive_id)
    LEFT JOIN motion mo USING (participant_id, drive_id, frame)
    WHERE fr.camera = 'scene' AND (fr.speed_mps IS NOT NULL OR mo.m2_smooth_px IS NOT NULL)
), islands AS (
    SELECT *, frame - row_number() OVER (PARTITION BY participant_id, drive_id ORDER BY frame)
              AS island
    FROM f WHERE still
)
SELECT participant_id, drive_id,
       row_number() OVER (PARTITION BY participant_id, drive_id ORDER BY min(frame)) AS halt_no,
       min(frame) AS start_frame, max(frame) AS end_frame,
       min(ts_utc) AS start_ts_utc, max(ts_utc) AS end_ts_utc,
       epoch(max(ts_utc)) - epoch(min(ts_utc)) AS duration_s, avg(dist_m) AS dist_m
FROM islands
GROUP BY participant_id, drive_id, island
HAVING epoch(max(ts_utc)) - epoch(min(ts_utc)) >= param('halt_min_s');

CREATE OR REPLACE VIEW int_ok_visits AS
SELECT * FROM visits WHERE reason IS NULL;

-- The stop-line crossing of each visit: inside the window, no further from the closest
-- approach than association_max_m; of those, the nearest crossed before the closest approach
-- (a stop line guards the junction from its near side: a line crossed after the mark is the
-- far side's crosswalk or the cross street's edge), else the nearest after it.
CREATE OR REPLACE VIEW visit_stopline AS
WITH c AS (
    SELECT v.visit_id, c.crossing_frame, c.crossing_ts_utc, c.crossing_dist_m,
           (c.crossing_dist_m > v.closest_dist_m,
            abs(c.crossing_dist_m - v.closest_dist_m)) AS preference
    FROM int_ok_visits v
    JOIN stopline_crossings c
      ON c.participant_id = v.participant_id AND c.drive_id = v.drive_id
     AND c.crossing_frame BETWEEN v.start_frame AND v.end_frame
     AND abs(c.crossing_dist_m - v.closest_dist_m) <= param('association_max_m')
)
SELECT visit_id,
       arg_min(crossing_frame, preference) AS crossing_frame,
       arg_min(crossing_ts_utc, preference) AS crossing_ts_utc,
       arg_min(crossing_dist_m, preference) AS crossing_dist_m,
       count(*) AS n_crossings_in_window
FROM c GROUP BY visit_id;

-- The turn of each visit: the turn whose peak is nearest the closest approach (by odometer),
-- within association_max_m; none means straight.
CREATE OR REPLACE VIEW int_visit_turn AS
WITH t AS (
    SELECT v.visit_id, tu.*, fp.dist_m AS peak_dist_m,
           abs(fp.dist_m - v.closest_dist_m) AS off_m
    FROM int_ok_visits v
    JOIN turns tu ON tu.participant_id = v.participant_id AND tu.drive_id = v.drive_id
     AND tu.peak_frame BETWEEN v.start_frame AND v.end_frame
    JOIN frames fp ON fp.participant_id = tu.participant_id AND fp.drive_id = tu.drive_id
     AND fp.camera = 'scene' AND fp.frame = tu.peak_frame
    WHERE abs(fp.dist_m - v.closest_dist_m) <= param('association_max_m')
)
SELECT visit_id, arg_min(direction, off_m) AS direction,
       arg_min(start_frame, off_m) AS turn_start_frame, arg_min(peak_frame, off_m) AS turn_peak_frame,
       arg_min(end_frame, off_m) AS turn_end_frame
FROM t GROUP BY visit_id;

-- The stretch of each visit whose signage detections count: from signage_before_m before the
-- closest approach to signage_after_m after it, inside the visit window. A back-to-back
-- neighbour's sign or light, seen on its own approach, does not count.
CREATE OR REPLACE VIEW int_sign_window AS
WITH first_probes AS (
    SELECT participant_id, drive_id, visit_id, closest_dist_m - param('signage_before_m') AS target_m
    FROM int_ok_visits
), last_probes AS (
    SELECT visit_id, participant_id, drive_id, closest_dist_m + param('signage_after_m') AS target
    FROM int_ok_visits
)
SELECT v.visit_id, v.participant_id, v.drive_id,
       greatest(v.start_frame, f.at_frame) AS first_frame,
       least(v.end_frame, l.at_frame) AS last_frame
FROM int_ok_visits v
JOIN odometer_at_or_past('first_probes') f USING (visit_id)
JOIN odometer_at_or_before('last_probes', false) l USING (visit_id);

-- Signage detections inside each visit's int_sign_window with the paper's spatial filters
-- [4.4]: stop signs right of stop_sign_min_x_share of the width and at most
-- stop_sign_max_height_px tall; traffic lights centred in the central
-- traffic_light_central_share and at most traffic_light_max_height_px tall (pixel limits refer
-- to reference_height_px rows).
CREATE OR REPLACE VIEW int_sign_detections AS
SELECT v.visit_id, o.frame, o."class", o.score, o.x0_px, o.y0_px, o.x1_px, o.y1_px,
       (o.x1_px - o.x0_px) * (o.y1_px - o.y0_px) AS area_px,
       coalesce(o.every_n_frames, 1) AS every_n_frames
FROM objects o
JOIN int_sign_window v ON v.participant_id = o.participant_id AND v.drive_id = o.drive_id
 AND o.frame BETWEEN v.first_frame AND v.last_frame
JOIN drives d ON d.participant_id = v.participant_id AND d.drive_id = v.drive_id
WHERE (o."class" = 'stop sign'
       AND (o.x0_px + o.x1_px) / 2 >= param('stop_sign_min_x_share') * d.scene_width_px
       AND (o.y1_px - o.y0_px) * param('reference_height_px') / d.scene_height_px
           <= param('stop_sign_max_height_px'))
   OR (o."class" = 'traffic light' AND on_signal_track(o.track_no, o.processor)
       AND abs((o.x0_px + o.x1_px) / 2 - d.scene_width_px / 2)
           <= param('traffic_light_central_share') * d.scene_width_px / 2
       AND (o.y1_px - o.y0_px) * param('reference_height_px') / d.scene_height_px
           <= param('traffic_light_max_height_px'));

-- Where a stop sign leaves the view [4.5]: the 150 px limit keeps false positives out of the
-- signage count, but a real sign keeps growing past it as the car pulls up to it, so the sign is
-- followed from its last qualifying detection through taller right-half detections (gaps of at
-- most stop_sign_track_gap_frames, at reference_fps) to the last frame it is seen at all.
CREATE OR REPLACE VIEW int_stop_sign_track AS
WITH qualified AS (
    SELECT visit_id, max(frame) AS last_frame FROM int_sign_detections
    WHERE "class" = 'stop sign' GROUP BY visit_id
), seen AS (
    SELECT q.visit_id, q.last_frame, o.frame,
           reference_frames(o.frame - lag(o.frame) OVER (PARTITION BY q.visit_id
                                                         ORDER BY o.frame), d.scene_fps) AS gap
    FROM objects o
    JOIN (qualified q JOIN int_ok_visits v USING (visit_id)
          JOIN drives d ON d.participant_id = v.participant_id AND d.drive_id = v.drive_id)
      ON o.participant_id = v.participant_id AND o.drive_id = v.drive_id
     AND o."class" = 'stop sign' AND o.frame BETWEEN q.last_frame AND v.end_frame
     AND (o.x0_px + o.x1_px) / 2 >= param('stop_sign_min_x_share') * d.scene_width_px
), cut AS (
    SELECT visit_id, last_frame,
           min(frame) FILTER (WHERE gap > param('stop_sign_track_gap_frames')) AS first_break
    FROM seen GROUP BY ALL
)
SELECT c.visit_id, c.last_frame AS qualified_last_frame,
       max(s.frame) FILTER (WHERE c.first_break IS NULL OR s.frame < c.first_break)
           AS tracked_last_frame
FROM cut c JOIN seen s USING (visit_id)
GROUP BY ALL;

-- A traffic light that qualified is followed through the boxes it shows outside the height
-- limit while it stays in the central share: growing past traffic_light_max_height_px as the car
-- pulls up under a near array, or seen small before it qualified. Runs of central light
-- detections in the window (gaps of at most traffic_light_track_gap_frames, at reference_fps)
-- that hold a qualifying one count on every frame. On the simulator's `hard` seed 9696 a day
-- array in the sun's glare qualified on 5 frames (15 at every 3rd) and was then seen 40-72 px
-- tall on 15 more: a signalised junction read `none`.
CREATE OR REPLACE VIEW int_light_followed AS
WITH central AS (
    SELECT w.visit_id, o.frame, any_value(d.scene_fps) AS fps,
           bool_or((o.y1_px - o.y0_px) * param('reference_height_px') / d.scene_height_px
                   <= param('traffic_light_max_height_px')) AS qualifies
    FROM objects o
    JOIN int_sign_window w ON w.participant_id = o.participant_id AND w.drive_id = o.drive_id
     AND o.frame BETWEEN w.first_frame AND w.last_frame
    JOIN drives d ON d.participant_id = w.participant_id AND d.drive_id = w.drive_id
    WHERE o."class" = 'traffic light' AND on_signal_track(o.track_no, o.processor)
      AND abs((o.x0_px + o.x1_px) / 2 - d.scene_width_px / 2)
          <= param('traffic_light_central_share') * d.scene_width_px / 2
    GROUP BY ALL
), gaps AS (
    SELECT *, coalesce(reference_frames(frame - lag(frame) OVER (PARTITION BY visit_id
                                                                 ORDER BY frame), fps)
                       > param('traffic_light_track_gap_frames'), true) AS starts_run
    FROM central
), runs AS (
    SELECT *, sum(starts_run::INT) OVER (PARTITION BY visit_id ORDER BY frame
                                         ROWS UNBOUNDED PRECEDING) AS run
    FROM gaps
)
SELECT visit_id, frame FROM runs
WHERE (visit_id, run) IN (SELECT (visit_id, run) FROM runs GROUP BY ALL HAVING bool_or(qualifies));

-- Signage by the > signage_min_frames rule; with both present, the one seen on more frames.
-- Stop signs count their qualifying frames, traffic lights the frames they were followed
-- through (int_light_followed). Where the detector ran on every Nth frame, each detection frame
-- stands for N frames. Frame counts are at reference_fps (the paper's 30): a 15 fps drive
-- needs half as many frames.
CREATE OR REPLACE VIEW visit_signage AS
WITH counts AS (
    SELECT v.visit_id,
           count(DISTINCT s.frame) FILTER (WHERE s."class" = 'stop sign')
               * coalesce(max(s.every_n_frames), 1) AS stop_sign_frames,
           (SELECT count(DISTINCT f.frame) FROM int_light_followed f
            WHERE f.visit_id = v.visit_id) * coalesce(max(s.every_n_frames), 1)
               AS traffic_light_frames,
           coalesce(max(s.every_n_frames), 1) AS every_n_frames,
           min(s.frame) FILTER (WHERE s."class" = 'stop sign') AS stop_sign_first_frame,
           max(s.frame) FILTER (WHERE s."class" = 'stop sign') AS stop_sign_last_frame
    FROM int_ok_visits v LEFT JOIN int_sign_detections s USING (visit_id)
    GROUP BY v.visit_id
), ran AS (
    SELECT participant_id, drive_id, objects_missing FROM int_processor_missing
)
SELECT c.*,
       CASE
           WHEN ran.objects_missing IS NOT NULL THEN NULL
           WHEN reference_frames(greatest(stop_sign_frames, traffic_light_frames), d.scene_fps)
                    <= param('signage_min_frames')
               THEN 'none'
           WHEN stop_sign_frames > traffic_light_frames THEN 'stop_sign'
           ELSE 'traffic_light'
       END AS signage,
       coalesce(t.tracked_last_frame, stop_sign_last_frame) + c.every_n_frames
           AS stop_sign_out_of_view_frame,
       ran.objects_missing AS missing
FROM counts c
JOIN int_ok_visits v USING (visit_id)
JOIN drives d ON d.participant_id = v.participant_id AND d.drive_id = v.drive_id
LEFT JOIN int_stop_sign_track t USING (visit_id)
LEFT JOIN ran ON ran.participant_id = v.participant_id AND ran.drive_id = v.drive_id;

-- Manoeuvre by proximity of a turn, else straight (NULL while motion has not run).
CREATE OR REPLACE VIEW visit_maneuver AS
SELECT v.visit_id,
       CASE WHEN p.motion_missing IS NULL THEN coalesce(t.direction, 'straight') END AS maneuver,
       t.turn_start_frame, t.turn_peak_frame, t.turn_end_frame,
       p.motion_missing AS missing
FROM int_ok_visits v
LEFT JOIN int_visit_turn t USING (visit_id)
LEFT JOIN int_processor_missing p USING (participant_id, drive_id);
