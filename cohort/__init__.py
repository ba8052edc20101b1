"""Cohort analysis: the lake's scan marts as polars frames, group comparisons, trends, reports."""

from drivelake.cohort.frames import METRICS, ZONES, frame
from drivelake.cohort.stats import compare, participant_means, trend

__all__ = ["METRICS", "ZONES", "compare", "frame", "participant_means", "trend"]
