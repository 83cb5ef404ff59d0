"""Which settings class each dvc.yaml stage has: the one list of the pipeline's stages in the package.

Kept out of :mod:`orthobim.settings`, which every stage imports: adding a stage here changes no
module a stage runs, so `dvc repro` reruns nothing for it. Only the tests and tools that walk
every stage (``tests/test_settings.py``, ``tests/test_pipeline_wiring.py``) read it.
"""

from __future__ import annotations

import importlib

#: Every dvc.yaml stage's settings class, ``module:Class``: where a stage's knobs are named,
#: typed, bounded and documented. Each lives beside the core that does the stage's work.
STAGES = {
    "synthesize": "orthobim.synth:Synthesize",
    "ingest": "orthobim.datasets:Ingest",
    "subsample": "orthobim.preprocess:Subsample",
    "remove_noise": "orthobim.preprocess:RemoveNoise",
    "separate_levels": "orthobim.levels:SeparateLevels",
    "compute_features": "orthobim.features:ComputeFeatures",
    "sample_training": "orthobim.classify:SampleTraining",
    "train_classifier": "orthobim.classify:TrainClassifier",
    "compare_classifiers": "orthobim.classify:CompareClassifiers",
    "classify_points": "orthobim.classify:ClassifyPoints",
    "parse_spaces": "orthobim.spaces:ParseSpaces",
    "extract_footprints": "orthobim.footprints:ExtractFootprints",
    "place_floorplan": "orthobim.floorplan:PlaceFloorplan",
    "fit_model": "orthobim.fitting:FitModel",
    "detect_openings": "orthobim.openings:DetectOpenings",
    "label_points": "orthobim.labelling:LabelPoints",
    "export_ifc": "orthobim.ifc:ExportIfc",
    "evaluate": "orthobim.evaluate.settings:Evaluate",
    "baseline": "orthobim.baseline:Baseline",
    "evaluate_baseline": "orthobim.evaluate.settings:EvaluateBaseline",
    "report": "orthobim.report:Report",
}

__all__ = ["STAGES", "settings_class"]


def settings_class(stage: str) -> type:
    """The settings class of a dvc.yaml stage, e.g. ``settings_class("fit_model")`` is ``FitModel``."""
    try:
        module, name = STAGES[stage].split(":")
    except KeyError:
        raise KeyError(f"no stage {stage!r}; the stages are {', '.join(STAGES)}") from None
    return getattr(importlib.import_module(module), name)
