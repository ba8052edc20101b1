-- The scene odometer and the lookups on it: the first frame at or past a distance, the last
-- frame at or before a distance or a time, and a frame by its number.
--
-- A lookup does not sort every frame of the lake. Frames are grouped in blocks of 64 frame
-- numbers with the distance and time range each spans. An as-of join onto these few rows
-- finds the block that holds the answer. An equality join on that block then finds the frame,
-- which also settles ties (frames stopped at one distance) by frame number. This relies on what
-- ingest writes: along a drive the odometer never decreases and the clock moves forward.

-- A number for each drive with scene frames: joins on it are much cheaper than on two strings.
CREATE OR REPLACE VIEW stg_drive_keys AS
SELECT participant_id, drive_id, row_number() OVER (ORDER BY participant_id, drive_id) AS drive_no
FROM (SELECT DISTINCT participant_id, drive_id FROM frames WHERE camera = 'scene');

CREATE OR REPLACE VIEW stg_scene_odometer AS
SELECT k.drive_no, f.frame, f.frame // 64 AS block, f.ts_utc, epoch(f.ts_utc) AS time_s, f.dist_m
FROM frames f
JOIN stg_drive_keys k USING (participant_id, drive_id)
WHERE f.camera = 'scene' AND f.ts_utc IS NOT NULL AND f.dist_m IS NOT NULL;

-- Per block: the range it spans, and which blocks an as-of join may land on. The first frame
-- at or past d lies in the first block whose top reaches d; the last frame at or before d (or
-- t) lies in the last block starting at or before it.
CREATE OR REPLACE VIEW int_odometer_blocks AS
WITH b AS (
    SELECT drive_no, block, min(dist_m) AS lo_m, max(dist_m) AS hi_m, min(time_s) AS lo_s,
           max(time_s) AS hi_s
    FROM stg_scene_odometer GROUP BY ALL
)
SELECT *,
       coalesce(hi_m > lag(hi_m) OVER w, true) AS first_to_reach_hi,
       coalesce(lo_m < lead(lo_m) OVER w, true) AS last_from_lo_m,
       coalesce(lo_s < lead(lo_s) OVER w, true) AS last_from_lo_s
FROM b
WINDOW w AS (PARTITION BY drive_no ORDER BY block);

-- Each lookup takes the name of a table or CTE of probes (participant_id, drive_id and the
-- target) and returns the probes' rows, each once and whole, plus at_frame, at_ts_utc and
-- at_dist_m (NULL where the drive has no such frame).
CREATE OR REPLACE MACRO odometer_probes(probes) AS TABLE
SELECT row_number() OVER () AS probe_no, q.*, k.drive_no
FROM query_table(probes) q LEFT JOIN stg_drive_keys k USING (participant_id, drive_id);

-- The first frame whose odometer is at or past target_m.
CREATE OR REPLACE MACRO odometer_at_or_past(probes) AS TABLE
WITH p AS MATERIALIZED (
    FROM odometer_probes(probes)
), hit AS (
    SELECT p.probe_no, min(o.frame) AS at_frame, arg_min(o.ts_utc, o.frame) AS at_ts_utc,
           arg_min(o.dist_m, o.frame) AS at_dist_m
    FROM stg_scene_odometer o
    JOIN (SELECT p.*, b.block FROM p
          ASOF JOIN (SELECT * FROM int_odometer_blocks WHERE first_to_reach_hi) b
            ON b.drive_no = p.drive_no AND p.target_m <= b.hi_m) p
      ON o.drive_no = p.drive_no AND o.block = p.block AND o.dist_m >= p.target_m
    GROUP BY p.probe_no
)
SELECT p.* EXCLUDE (probe_no, drive_no), h.at_frame, h.at_ts_utc, h.at_dist_m
FROM p LEFT JOIN hit h USING (probe_no);

-- The last frame at or before `target`: of travel (by_time false, target in metres), or of
-- time (by_time true, target in epoch seconds: where the car was at that time).
CREATE OR REPLACE MACRO odometer_at_or_before(probes, by_time) AS TABLE
WITH p AS MATERIALIZED (
    FROM odometer_probes(probes)
), hit AS (
    SELECT p.probe_no, max(o.frame) AS at_frame, arg_max(o.ts_utc, o.frame) AS at_ts_utc,
           arg_max(o.dist_m, o.frame) AS at_dist_m
    FROM stg_scene_odometer o
    JOIN (SELECT p.*, b.block FROM p
          ASOF JOIN (SELECT drive_no, block, CASE WHEN by_time THEN lo_s ELSE lo_m END AS lo
                     FROM int_odometer_blocks
                     WHERE CASE WHEN by_time THEN last_from_lo_s ELSE last_from_lo_m END) b
            ON b.drive_no = p.drive_no AND p.target >= b.lo) p
      ON o.drive_no = p.drive_no AND o.block = p.block
     AND CASE WHEN by_time THEN o.time_s ELSE o.dist_m END <= p.target
    GROUP BY p.probe_no
)
SELECT p.* EXCLUDE (probe_no, drive_no), h.at_frame, h.at_ts_utc, h.at_dist_m
FROM p LEFT JOIN hit h USING (probe_no);

-- The frame numbered target_frame (its time and odometer).
CREATE OR REPLACE MACRO odometer_at_frame(probes) AS TABLE
WITH p AS MATERIALIZED (
    FROM odometer_probes(probes)
), hit AS (
    SELECT p.probe_no, o.frame AS at_frame, o.ts_utc AS at_ts_utc, o.dist_m AS at_dist_m
    FROM stg_scene_odometer o
    JOIN p ON o.drive_no = p.drive_no AND o.frame = p.target_frame
)
SELECT p.* EXCLUDE (probe_no, drive_no), h.at_frame, h.at_ts_utc, h.at_dist_m
FROM p LEFT JOIN hit h USING (probe_no);
