-- staging: frames on the fitted drive clock, and cabin frames paired with scene frames.

CREATE OR REPLACE VIEW stg_frames AS
SELECT participant_id, drive_id, camera, frame, pts_s, ts_utc, speed_mps, dist_m,
       time_flag, speed_flag
FROM frames
WHERE ts_utc IS NOT NULL;

-- Each scene frame with the cabin frame nearest before-or-at it on the drive clock
-- (as-of join), and the gap between the two in seconds.
CREATE OR REPLACE VIEW frame_pairs AS
SELECT s.participant_id, s.drive_id,
       s.frame AS scene_frame, c.frame AS cabin_frame,
       s.ts_utc,
       epoch(s.ts_utc) - epoch(c.ts_utc) AS pair_gap_s
FROM (SELECT * FROM stg_frames WHERE camera = 'scene') s
ASOF LEFT JOIN (SELECT * FROM stg_frames WHERE camera = 'cabin') c
  ON s.participant_id = c.participant_id AND s.drive_id = c.drive_id AND s.ts_utc >= c.ts_utc;
