# The orthobim pipeline. Every path lives in a dvc.yaml; every value lives in params.yaml.
# This file holds what the datasets share (the scanner simulator, the classifier's training)
# and each dataset's report; every other stage of dataset NAME is in pipelines/NAME/dvc.yaml,
# written from pipelines/dataset.yaml, with its own dvc.lock beside it.
# `dvc repro` builds every dataset (each report needs its dataset's whole pipeline);
# `dvc repro pipelines/demo/dvc.yaml:compute_features` one stage of one dataset (and what it needs);
# `dvc repro pipelines/demo/dvc.yaml` all of demo's stages but its report.
# Products of dataset NAME land in data/NAME/, its metrics in metrics/NAME/.
# Every command runs its script with PYTHONPATH=src, so that a run imports the library of the
# copy it runs in (an experiment's temporary copy included), not the editable install's.
# Code deps (the stage script and every module it imports) are written by
# `python scripts/stage_deps.py`, never by hand; tests/test_cache.py checks them.

stages:
  # The scanner simulator: a synthetic building with exact ground truth in data/raw/NAME/.
  synthesize:
    foreach: ${synthesize.buildings}
    do:
      cmd: PYTHONPATH=src python stages/synthesize.py --name ${key} --out data/raw/${key} --preview data/${key}/scan_truth.png
      deps:
        - stages/synthesize.py
        - src/orthobim/__init__.py
        - src/orthobim/errors.py
        - src/orthobim/frame.py
        - src/orthobim/io.py
        - src/orthobim/pipeline.py
        - src/orthobim/plots.py
        - src/orthobim/schema.py
        - src/orthobim/settings.py
        - src/orthobim/synth/__init__.py
        - src/orthobim/synth/clutter.py
        - src/orthobim/synth/layout.py
        - src/orthobim/synth/mesh.py
        - src/orthobim/synth/params.py
        - src/orthobim/synth/reference.py
        - src/orthobim/synth/scanner.py
      params:
        - synthesize.layout
        - synthesize.scanner
        - synthesize.buildings.${key}
      outs:
        - data/raw/${key}
      plots:
        - data/${key}/scan_truth.png

  # The classifier's training pool: one balanced sample per labelled training dataset.
  sample_training:
    foreach: ${sample_training.datasets}
    do:
      cmd: PYTHONPATH=src python stages/sample_training.py --name ${item} data/${item}/features.parquet data/training/${item}.parquet
      deps:
        - stages/sample_training.py
        - src/orthobim/__init__.py
        - src/orthobim/classify.py
        - src/orthobim/errors.py
        - src/orthobim/evaluate/__init__.py
        - src/orthobim/evaluate/classification.py
        - src/orthobim/io.py
        - src/orthobim/pipeline.py
        - src/orthobim/schema.py
        - src/orthobim/settings.py
        - data/${item}/features.parquet
      params:
        - seed
        - sample_training.per_class
        - compute_features.features
        - compute_features.extra_features
      outs:
        - data/training/${item}.parquet

  train_classifier:
    cmd: PYTHONPATH=src python stages/train_classifier.py data/training data/classifier/tree.joblib metrics/train/classifier.json data/classifier/confusion.png
    deps:
      - stages/train_classifier.py
      - src/orthobim/__init__.py
      - src/orthobim/classify.py
      - src/orthobim/errors.py
      - src/orthobim/evaluate/__init__.py
      - src/orthobim/evaluate/classification.py
      - src/orthobim/io.py
      - src/orthobim/pipeline.py
      - src/orthobim/plots.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/training
    params:
      - seed
      - train_classifier
      - sample_training.datasets
    outs:
      - data/classifier/tree.joblib
      - metrics/train/classifier.json:
          cache: false
    plots:
      - data/classifier/confusion.png

  # Table 6: naive Bayes and the SVM beside the tree, on its split. Its own stage, so a sweep of
  # the tree's settings leaves libsvm's minutes cached.
  compare_classifiers:
    cmd: PYTHONPATH=src python stages/compare_classifiers.py data/training metrics/train/compare_classifiers.json data/classifier/compare.png
    deps:
      - stages/compare_classifiers.py
      - src/orthobim/__init__.py
      - src/orthobim/classify.py
      - src/orthobim/errors.py
      - src/orthobim/evaluate/__init__.py
      - src/orthobim/evaluate/classification.py
      - src/orthobim/io.py
      - src/orthobim/pipeline.py
      - src/orthobim/plots.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/training
    params:
      - seed
      - compare_classifiers
      - sample_training.datasets
      - train_classifier.test_size
      - train_classifier.ceiling_datasets
    outs:
      - metrics/train/compare_classifiers.json:
          cache: false
    plots:
      - data/classifier/compare.png

  # One self-contained HTML page per dataset (no times: `orthobim report NAME` adds them).
  # With the [32] baseline's scores beside ours and the sweeps' curves (orthobim sweep STUDY).
  report:
    foreach: ${datasets}
    do:
      cmd: >-
        PYTHONPATH=src python stages/report.py --name ${key} --metrics metrics/${key} --data data/${key}
        --baseline metrics/${key}/baseline_scores.json --sweeps metrics/sweeps data/${key}/report.html
      deps:
        - stages/report.py
        - src/orthobim/__init__.py
        - src/orthobim/errors.py
        - src/orthobim/evaluate/__init__.py
        - src/orthobim/evaluate/headline.py
        - src/orthobim/io.py
        - src/orthobim/pipeline.py
        - src/orthobim/report.py
        - src/orthobim/schema.py
        - src/orthobim/settings.py
        - metrics/${key}/headline.json
        - metrics/${key}/ingest.json
        - metrics/${key}/subsample.json
        - metrics/${key}/remove_noise.json
        - metrics/${key}/classification.json
        - metrics/${key}/parse_spaces.json
        - metrics/${key}/spaces.json
        - metrics/${key}/fit_model.json
        - metrics/${key}/model.json
        - metrics/${key}/detect_openings.json
        - metrics/${key}/openings.json
        - metrics/${key}/baseline_scores.json
        - metrics/sweeps
        - data/${key}/storeys.json
        - data/${key}/adjacency.json
        - data/${key}/confusion.png
        - data/${key}/spaces.png
        - data/${key}/plan.png
        - data/${key}/model_3d.png
        - data/${key}/openings.png
      outs:
        - data/${key}/report.html
