"""The bundled, offline OCR model (PP-OCR via RapidOCR on onnxruntime), loaded once per process.

Reading a fixed overlay crop uses recognition only (~10-20 ms a field); proposing overlay boxes
uses text detection with word boxes on a few frames.
"""

from __future__ import annotations

import logging
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import lru_cache
from typing import Final

import numpy as np

MIN_CROP_HEIGHT_PX: Final = 32  # PP-OCR recognises at 48 px line height; tiny crops are upscaled
REC_HEIGHT_PX: Final = 48
# recognition pads each line to at least this width: PP-OCR's default 320 costs a short field
# (a clock, a speed) as much as a long line, 30 ms a call where 96 takes 12-18 ms and reads the
# same text on every simulated style and real frame but one kind (benchmarks.overlay_styles,
# overlay_zoo); the overlay pass 0.77 -> about 0.8 of decode-only (medians 0.83, 0.78 of two
# runs of benchmarks.ingest_throughput). Seven-segment digits read worse
# so padded (stacked LED panels 100% -> 82.5% of frames), so those cameras keep the default.
NARROW_REC_WIDTH_PX: Final = 96
DEFAULT_REC_WIDTH_PX: Final = 320
# a column whose gray range is under this share of the crop's holds no text (a plain band);
# such columns at either end are cut off before recognition, whose cost grows with the width
BLANK_COLUMN_SHARE: Final = 0.2
MIN_TEXT_RANGE_GRAY: Final = 8


@dataclass(frozen=True)
class Word:
    text: str
    score: float
    x0_px: int
    y0_px: int
    x1_px: int
    y1_px: int


@lru_cache(maxsize=2)
def _engine(min_width_px: int = NARROW_REC_WIDTH_PX):
    from rapidocr import RapidOCR

    engine = RapidOCR(params={"Global.log_level": "error", "Global.text_score": 0.0,
                              "EngineConfig.onnxruntime.intra_op_num_threads": 1,
                              "Rec.rec_img_shape": [3, REC_HEIGHT_PX, min_width_px]})
    logging.getLogger("RapidOCR").setLevel(logging.ERROR)
    return engine


@lru_cache(maxsize=1)
def executor() -> ThreadPoolExecutor:
    """The one thread that runs recognition beside decoding (onnxruntime releases the GIL)."""
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix="ocr")


def _as_bgr(image: np.ndarray) -> np.ndarray:
    if image.ndim == 2:
        image = np.repeat(image[:, :, None], 3, axis=2)
    height = image.shape[0]
    if height < MIN_CROP_HEIGHT_PX:
        import cv2

        scale = MIN_CROP_HEIGHT_PX / height
        image = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
    return np.ascontiguousarray(image)


def blank_ends_trimmed(crop: np.ndarray) -> np.ndarray:
    """`crop` without the plain columns at its left and right ends, less a margin of half its
    height (a field box drawn over a band's empty end: 415 -> 255 px for `30 KM/H`, 34 ->
    24 ms a recognition). Text over the scene has no plain columns and is left whole."""
    column_range = (crop.max(axis=0) - crop.min(axis=0)).reshape(crop.shape[1], -1).max(axis=1)
    overall = int(column_range.max(initial=0))
    busy = np.flatnonzero(column_range >= max(MIN_TEXT_RANGE_GRAY, BLANK_COLUMN_SHARE * overall))
    if len(busy) == 0:
        return crop
    margin = crop.shape[0] // 2
    return crop[:, max(0, busy[0] - margin):busy[-1] + 1 + margin]


def recognise(crop: np.ndarray, min_width_px: int = NARROW_REC_WIDTH_PX) -> tuple[str, float]:
    """Text and confidence of a one-line crop (gray or BGR); ('', 0.0) when nothing is read.
    `min_width_px`: the width recognition pads the line to (see NARROW_REC_WIDTH_PX)."""
    result = _engine(min_width_px)(_as_bgr(blank_ends_trimmed(crop)), use_det=False,
                                   use_cls=False)
    if not result.txts:
        return "", 0.0
    return " ".join(result.txts).strip(), float(min(result.scores))


def detect_words(image: np.ndarray) -> list[Word]:
    """Every word the detector finds in `image`, with its box in `image` pixels."""
    # no orientation classifier: overlays are never upside down, and it turns seven-segment
    # digits round ('05/04/2026' read as '9202/h0/50')
    result = _engine()(_as_bgr(image), use_det=True, use_cls=False, use_rec=True,
                       return_word_box=True)  # rapidocr keeps flags from the last call
    words: list[Word] = []
    if not result.txts:  # nothing found comes back as a flat ('', 1.0, None)
        return words
    for line in result.word_results:
        for text, score, box in line:
            pts = np.asarray(box, dtype=float)
            words.append(Word(str(text), float(score), int(pts[:, 0].min()), int(pts[:, 1].min()),
                              int(np.ceil(pts[:, 0].max())), int(np.ceil(pts[:, 1].max()))))
    return words
