-- visits: one pass of one drive past one intersection mark, with its +-100 m window.
--
-- 0. A fix further than visit_outlier_m from where its two neighbours put it (interpolated in
--    time) is a GPS outlier and takes no part (the 15-30 m spikes of phone-grade receivers).
-- 1. Waypoints within visit_search_radius_m of a mark form passes (gaps-and-islands over the
--    drive's usable waypoints in time order): leaving the radius ends a pass.
-- 2. The closest approach of each pass is found on the segments between consecutive waypoints
--    (the mark projected onto each segment, in metres east/north of the mark), so a pass whose
--    nearest fix is 30 m off but whose track runs through the mark is still found.
-- 3. The approach point's position along the segment is carried onto the odometer (`dist_m`
--    of the scene frames at the two fixes), which is steadier than GPS time when speed varies;
--    the window is the scene frames within visit_half_window_m of that odometer value.
-- 4. Passes whose closest approach falls outside the video's time span (a log that ran longer
--    than the camera), that come no nearer than visit_max_approach_m, whose nearest segment
--    spans a GPS gap, or whose drive has no odometer, are kept with a `reason` and no window.

CREATE OR REPLACE MACRO east_m(lon, mark_lat, mark_lon) AS
    6371008.8 * radians(lon - mark_lon) * cos(radians(mark_lat));
CREATE OR REPLACE MACRO north_m(lat, mark_lat) AS 6371008.8 * radians(lat - mark_lat);

CREATE OR REPLACE MACRO haversine_m(lat1, lon1, lat2, lon2) AS
    2 * 6371008.8 * asin(sqrt(
        sin(radians(lat2 - lat1) / 2) ^ 2
        + cos(radians(lat1)) * cos(radians(lat2)) * sin(radians(lon2 - lon1) / 2) ^ 2));

-- How far along the line from an earlier fix p to a later one n the fix f should lie: by the
-- scene odometer where the video covers all three, else by time (a car braking to a halt
-- covers most of the way between two fixes in the first half of the time).
CREATE OR REPLACE MACRO line_share(f, p, n) AS
    coalesce((f.odo - p.odo) / nullif(n.odo - p.odo, 0), (f.t - p.t) / nullif(n.t - p.t, 0));

-- How far the fix f lies from the point `share` of the way from p to n.
CREATE OR REPLACE MACRO off_line_m(f, p, n, share) AS
    haversine_m(f.lat, f.lon, p.lat + share * (n.lat - p.lat), p.lon + share * (n.lon - p.lon));

-- Usable fixes with their distance from the line through their neighbours (NULL at the ends):
-- the least of the lines from the 1st, 2nd and 3rd fix before to the same after, so that up to
-- two outliers in a row do not throw out the good fixes beside them (on a `hard` cohort two
-- outliers in a row at a red light took four good fixes with them, and the visit read
-- `gps_gap`), while two outliers thrown alike do not vouch for each other (a line from a good
-- fix to one of them runs near the other).
-- `track_part` counts the home-zone fixes before each (ingest/privacy.py: kept without a
-- position): no line, neighbour or interpolation joins fixes either side of a zone.
CREATE OR REPLACE VIEW stg_fixes AS
WITH parts AS (
    SELECT *, count(*) FILTER (WHERE flag = 'private')
                  OVER (PARTITION BY participant_id, drive_id ORDER BY ts_utc, seq) AS track_part
    FROM waypoints
), usable AS (
    SELECT participant_id, drive_id, seq, ts_utc, lat_deg, lon_deg, track_part,
           epoch(ts_utc) AS target
    FROM parts WHERE usable
), odo AS (  -- each fix as a point in time, place and travel (odo NULL outside the video);
             -- a plain as-of join, not odometer_at_or_before: per drive it is as cheap, and
             -- the macro's CTEs doubled the time to bind every view live (51 -> 142 s)
    SELECT u.participant_id, u.drive_id, u.seq, u.ts_utc, u.lat_deg, u.lon_deg, u.track_part,
           {'t': u.target, 'lat': u.lat_deg, 'lon': u.lon_deg,
            'odo': CASE WHEN u.target <= f.time_s + 1.0 THEN f.dist_m END} AS fix
    FROM usable u
    ASOF LEFT JOIN (SELECT participant_id, drive_id, epoch(ts_utc) AS time_s, dist_m FROM frames
                    WHERE camera = 'scene' AND ts_utc IS NOT NULL AND dist_m IS NOT NULL) f
      ON f.participant_id = u.participant_id AND f.drive_id = u.drive_id AND u.target >= f.time_s
), nb AS (
    SELECT *, lag(fix, 1) OVER w AS p1, lag(fix, 2) OVER w AS p2, lag(fix, 3) OVER w AS p3,
           lead(fix, 1) OVER w AS n1, lead(fix, 2) OVER w AS n2, lead(fix, 3) OVER w AS n3
    FROM odo
    WINDOW w AS (PARTITION BY participant_id, drive_id, track_part ORDER BY ts_utc, seq)
), shares AS (
    SELECT *, line_share(fix, p1, n1) AS s1, line_share(fix, p2, n2) AS s2,
           line_share(fix, p3, n3) AS s3
    FROM nb
)
SELECT participant_id, drive_id, seq, ts_utc, lat_deg, lon_deg, track_part,
       least(off_line_m(fix, p1, n1, s1), off_line_m(fix, p2, n2, s2),
             off_line_m(fix, p3, n3, s3)) AS off_track_m
FROM shares;

CREATE OR REPLACE VIEW int_track AS
SELECT participant_id, drive_id, ts_utc, lat_deg, lon_deg, track_part,
       row_number() OVER (PARTITION BY participant_id, drive_id ORDER BY ts_utc, seq) AS fix_no
FROM stg_fixes
WHERE coalesce(off_track_m, 0) <= param('visit_outlier_m');

-- Marks inside a participant's home zones (privacy_zones, a zone's ring in lon/lat; a ray cast
-- east from the mark crosses its edges an odd number of times): no visit is made there.
CREATE OR REPLACE VIEW int_private_marks AS
WITH edges AS (
    SELECT participant_id, zone_id, lat_deg AS lat0, lon_deg AS lon0,
           lead(lat_deg) OVER w AS lat1, lead(lon_deg) OVER w AS lon1
    FROM privacy_zones
    WINDOW w AS (PARTITION BY zone_id ORDER BY vertex_no)
), inside AS (
    SELECT e.participant_id, e.zone_id, m.mark_id
    FROM marks m JOIN edges e
      ON e.lat1 IS NOT NULL AND (e.lat0 > m.lat_deg) <> (e.lat1 > m.lat_deg)
     AND m.lon_deg < e.lon0 + (m.lat_deg - e.lat0) * (e.lon1 - e.lon0) / (e.lat1 - e.lat0)
    GROUP BY ALL
    HAVING count(*) % 2 = 1
)
SELECT DISTINCT d.participant_id, i.mark_id
FROM inside i JOIN (SELECT DISTINCT participant_id FROM drives) d
  ON i.participant_id IS NULL OR i.participant_id = d.participant_id;

-- Segments between consecutive fixes, positioned relative to each nearby mark.
CREATE OR REPLACE VIEW int_mark_segments AS
WITH seg AS (
    SELECT participant_id, drive_id, fix_no,
           ts_utc AS a_ts, lat_deg AS a_lat, lon_deg AS a_lon,
           lead(ts_utc) OVER w AS b_ts, lead(lat_deg) OVER w AS b_lat, lead(lon_deg) OVER w AS b_lon
    FROM int_track
    WINDOW w AS (PARTITION BY participant_id, drive_id, track_part ORDER BY fix_no)
), grid AS (  -- cells of one search reach: a mark meets only segments in its 3x3 cells
    SELECT (param('visit_search_radius_m') + 100) / 111000.0 AS lat_cell_deg,
           (param('visit_search_radius_m') + 100) / 111000.0
               / cos(radians(least(80, coalesce(max(abs(lat_deg)), 0)))) AS lon_cell_deg
    FROM marks
), mark_cells AS (
    SELECT m.mark_id, m.lat_deg, m.lon_deg,
           floor(m.lat_deg / g.lat_cell_deg)::BIGINT + di AS cell_i,
           floor(m.lon_deg / g.lon_cell_deg)::BIGINT + dj AS cell_j
    FROM marks m, grid g, range(-1, 2) a(di), range(-1, 2) b(dj)
), seg_cells AS (
    SELECT s.*, floor(s.a_lat / g.lat_cell_deg)::BIGINT AS cell_i,
           floor(s.a_lon / g.lon_cell_deg)::BIGINT AS cell_j
    FROM seg s, grid g
), rel AS (
    SELECT s.*, m.mark_id,
           east_m(s.a_lon, m.lat_deg, m.lon_deg) AS a_e, north_m(s.a_lat, m.lat_deg) AS a_n,
           east_m(coalesce(s.b_lon, s.a_lon), m.lat_deg, m.lon_deg) AS b_e,
           north_m(coalesce(s.b_lat, s.a_lat), m.lat_deg) AS b_n
    FROM seg_cells s
    JOIN mark_cells m USING (cell_i, cell_j)
    ANTI JOIN int_private_marks p ON p.participant_id = s.participant_id AND p.mark_id = m.mark_id
), proj AS (
    SELECT *,
           greatest(0.0, least(1.0, CASE WHEN (b_e - a_e) ^ 2 + (b_n - a_n) ^ 2 > 0
               THEN -(a_e * (b_e - a_e) + a_n * (b_n - a_n)) / ((b_e - a_e) ^ 2 + (b_n - a_n) ^ 2)
               ELSE 0.0 END)) AS frac
    FROM rel
)
SELECT participant_id, drive_id, mark_id, fix_no, a_ts, b_ts, frac,
       sqrt(a_e ^ 2 + a_n ^ 2) AS a_dist_m,
       sqrt((a_e + frac * (b_e - a_e)) ^ 2 + (a_n + frac * (b_n - a_n)) ^ 2) AS approach_m,
       epoch(coalesce(b_ts, a_ts)) - epoch(a_ts) AS span_s
FROM proj;

-- Passes: runs of consecutive fixes inside the search radius.
CREATE OR REPLACE VIEW int_passes AS
WITH inside AS (
    SELECT *, fix_no - row_number() OVER (PARTITION BY participant_id, drive_id, mark_id
                                          ORDER BY fix_no) AS island
    FROM int_mark_segments
    WHERE a_dist_m <= param('visit_search_radius_m')
), numbered AS (
    SELECT *, dense_rank() OVER (PARTITION BY participant_id, drive_id, mark_id ORDER BY island)
              AS pass_no
    FROM inside
)
SELECT participant_id, drive_id, mark_id, pass_no,
       arg_min(a_ts, approach_m) AS a_ts, arg_min(b_ts, approach_m) AS b_ts,
       arg_min(frac, approach_m) AS frac, min(approach_m) AS approach_m,
       arg_min(span_s, approach_m) AS span_s
FROM numbered
GROUP BY ALL;

CREATE OR REPLACE VIEW visits AS
WITH drive_odo AS (
    SELECT k.participant_id, k.drive_id, min(b.lo_m) AS first_odo_m, max(b.hi_m) AS drive_dist_m,
           min(b.lo_s) AS video_start_s, max(b.hi_s) AS video_end_s
    FROM int_odometer_blocks b JOIN stg_drive_keys k USING (drive_no)
    GROUP BY ALL
), fix_probes AS (  -- the odometer at both fixes of the nearest segment
    SELECT participant_id, drive_id, mark_id, pass_no, 'a' AS fix, epoch(a_ts) AS target
    FROM int_passes
    UNION ALL
    SELECT participant_id, drive_id, mark_id, pass_no, 'b', epoch(coalesce(b_ts, a_ts))
    FROM int_passes
), fix_odo AS (
    SELECT participant_id, drive_id, mark_id, pass_no,
           max(at_dist_m) FILTER (WHERE fix = 'a') AS a_odo_m,
           max(at_dist_m) FILTER (WHERE fix = 'b') AS b_odo_m
    FROM odometer_at_or_before('fix_probes', true)
    GROUP BY ALL
), closest AS (
    SELECT p.*, d.drive_dist_m,
           coalesce(f.a_odo_m, d.first_odo_m)
           + p.frac * (coalesce(f.b_odo_m, d.first_odo_m) - coalesce(f.a_odo_m, d.first_odo_m))
               AS closest_dist_m,
           CASE
               WHEN epoch(p.a_ts) + p.frac * p.span_s NOT BETWEEN d.video_start_s AND d.video_end_s
                   THEN 'outside_video'
               WHEN p.approach_m > param('visit_max_approach_m') THEN 'too_far'
               WHEN p.span_s > param('visit_max_gps_gap_s') THEN 'gps_gap'
               WHEN d.first_odo_m IS NULL THEN 'no_odometer'
           END AS reason
    FROM int_passes p
    LEFT JOIN fix_odo f USING (participant_id, drive_id, mark_id, pass_no)
    LEFT JOIN drive_odo d USING (participant_id, drive_id)
), ahead AS (  -- first frame at or past: the window start and the closest approach
    SELECT participant_id, drive_id, mark_id, pass_no, 'start' AS what,
           closest_dist_m - param('visit_half_window_m') AS target_m
    FROM closest WHERE reason IS NULL
    UNION ALL
    SELECT participant_id, drive_id, mark_id, pass_no, 'closest', closest_dist_m
    FROM closest WHERE reason IS NULL
), behind AS (  -- last frame at or before the window end
    SELECT participant_id, drive_id, mark_id, pass_no,
           closest_dist_m + param('visit_half_window_m') AS target
    FROM closest WHERE reason IS NULL
), win AS (
    SELECT participant_id, drive_id, mark_id, pass_no,
           max(at_frame) FILTER (WHERE what = 'start') AS start_frame,
           max(at_ts_utc) FILTER (WHERE what = 'start') AS start_ts_utc,
           max(at_dist_m) FILTER (WHERE what = 'start') AS start_dist_m,
           max(at_frame) FILTER (WHERE what = 'closest') AS closest_frame,
           max(at_ts_utc) FILTER (WHERE what = 'closest') AS closest_ts_utc
    FROM odometer_at_or_past('ahead') GROUP BY ALL
)
SELECT c.participant_id, c.drive_id,
       c.drive_id || '_' || c.mark_id || '_' || c.pass_no AS visit_id,
       c.mark_id, c.pass_no, round(c.approach_m, 2) AS approach_m,
       w.closest_frame, w.closest_ts_utc, c.closest_dist_m,
       w.start_frame, w.start_ts_utc, w.start_dist_m,
       b.at_frame AS end_frame, b.at_ts_utc AS end_ts_utc, b.at_dist_m AS end_dist_m,
       CASE WHEN c.reason IS NULL  -- NULL: no window, so nothing to clip
           THEN c.closest_dist_m - param('visit_half_window_m') < 0 END AS clipped_start,
       CASE WHEN c.reason IS NULL
           THEN c.closest_dist_m + param('visit_half_window_m') > c.drive_dist_m END AS clipped_end,
       c.reason
FROM closest c
LEFT JOIN win w USING (participant_id, drive_id, mark_id, pass_no)
LEFT JOIN odometer_at_or_before('behind', false) b USING (participant_id, drive_id, mark_id, pass_no);

-- Where each scene frame was: the cleaned track interpolated linearly in time between the
-- fixes before and after the frame (NULL outside the track). For maps and the explorer.
CREATE OR REPLACE VIEW frame_positions AS
WITH f AS (
    SELECT participant_id, drive_id, frame, ts_utc, dist_m FROM frames WHERE camera = 'scene'
), before AS (
    SELECT f.*, t.ts_utc AS t0, t.lat_deg AS lat0, t.lon_deg AS lon0, t.track_part AS part0
    FROM f ASOF LEFT JOIN int_track t
      ON t.participant_id = f.participant_id AND t.drive_id = f.drive_id AND f.ts_utc >= t.ts_utc
), around AS (
    SELECT b.*, t.ts_utc AS t1, t.lat_deg AS lat1, t.lon_deg AS lon1, t.track_part AS part1
    FROM before b ASOF LEFT JOIN int_track t
      ON t.participant_id = b.participant_id AND t.drive_id = b.drive_id AND b.ts_utc <= t.ts_utc
)
SELECT participant_id, drive_id, frame, ts_utc, dist_m,
       CASE WHEN part1 <> part0 THEN NULL  -- across a home zone
            WHEN t1 = t0 THEN lat0
            ELSE lat0 + (lat1 - lat0) * (epoch(ts_utc) - epoch(t0)) / (epoch(t1) - epoch(t0))
       END AS lat_deg,
       CASE WHEN part1 <> part0 THEN NULL
            WHEN t1 = t0 THEN lon0
            ELSE lon0 + (lon1 - lon0) * (epoch(ts_utc) - epoch(t0)) / (epoch(t1) - epoch(t0))
       END AS lon_deg
FROM around;
