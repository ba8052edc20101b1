"""Estimated visits against ground truth: `drivelake evaluate` (the paper's section 5.1)."""

from drivelake.evaluation.run import evaluate

__all__ = ["evaluate"]
