"""Scores of the pipeline's results against ground truth (section 4 of the paper).

One module per kind of result, in pipeline order; every function takes plain arrays, tables
or model dicts and returns JSON-ready dicts (Python numbers, ``None`` where a score is
undefined), so a stage writes them with :func:`orthobim.io.write_json` unchanged.

- :mod:`~orthobim.evaluate.classification`: precision, recall, F1, overall accuracy (Tables 1, 4-6).
- :mod:`~orthobim.evaluate.spaces`: space counts and the Rand Index (Table 7).
- :mod:`~orthobim.evaluate.model`: buffered wall matching and parameter errors, room IoU (Tables 9-11).
"""

from orthobim.evaluate.classification import SCORED_CODES, classification_metrics, has_ground_truth
from orthobim.evaluate.model import evaluate_model, transform_model, wall_pairs
from orthobim.evaluate.spaces import space_metrics

__all__ = [
    "SCORED_CODES",
    "classification_metrics",
    "has_ground_truth",
    "space_metrics",
    "evaluate_model",
    "transform_model",
    "wall_pairs",
]
