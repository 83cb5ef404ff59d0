# The stages of dataset train_1, written from pipelines/dataset.yaml by `orthobim add` or
# `python scripts/stage_deps.py`: edit the template and rerun that, not this file.

stages:
  # Any scan format to the canonical point table (float64 metres, ground truth if any).
  ingest:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/ingest.py --name train_1 data/raw/train_1 data/train_1/points.parquet metrics/train_1/ingest.json
    deps:
      - stages/ingest.py
      - src/orthobim/__init__.py
      - src/orthobim/datasets.py
      - src/orthobim/errors.py
      - src/orthobim/io.py
      - src/orthobim/pipeline.py
      - src/orthobim/readers/__init__.py
      - src/orthobim/readers/coordinates.py
      - src/orthobim/readers/e57.py
      - src/orthobim/readers/failures.py
      - src/orthobim/readers/fields.py
      - src/orthobim/readers/formats.py
      - src/orthobim/readers/labels.py
      - src/orthobim/readers/las.py
      - src/orthobim/readers/parquet.py
      - src/orthobim/readers/pcd.py
      - src/orthobim/readers/ply.py
      - src/orthobim/readers/scans.py
      - src/orthobim/readers/text.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/raw/train_1
    params:
      - datasets.train_1
    outs:
      - data/train_1/points.parquet
      - metrics/train_1/ingest.json:
          cache: false

  subsample:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/subsample.py data/train_1/points.parquet data/train_1/subsampled.parquet metrics/train_1/subsample.json
    deps:
      - stages/subsample.py
      - src/orthobim/__init__.py
      - src/orthobim/errors.py
      - src/orthobim/io.py
      - src/orthobim/pipeline.py
      - src/orthobim/preprocess.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/train_1/points.parquet
    params:
      - subsample
    outs:
      - data/train_1/subsampled.parquet
      - metrics/train_1/subsample.json:
          cache: false

  remove_noise:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/remove_noise.py data/train_1/subsampled.parquet data/train_1/denoised.parquet metrics/train_1/remove_noise.json
    deps:
      - stages/remove_noise.py
      - src/orthobim/__init__.py
      - src/orthobim/errors.py
      - src/orthobim/io.py
      - src/orthobim/pipeline.py
      - src/orthobim/preprocess.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/train_1/subsampled.parquet
    params:
      - remove_noise
    outs:
      - data/train_1/denoised.parquet
      - metrics/train_1/remove_noise.json:
          cache: false

  separate_levels:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/separate_levels.py data/train_1/denoised.parquet data/train_1/levels.parquet data/train_1/storeys.json
    deps:
      - stages/separate_levels.py
      - src/orthobim/__init__.py
      - src/orthobim/errors.py
      - src/orthobim/features.py
      - src/orthobim/frame.py
      - src/orthobim/io.py
      - src/orthobim/levels.py
      - src/orthobim/pipeline.py
      - src/orthobim/preprocess.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/train_1/denoised.parquet
    params:
      - separate_levels
    outs:
      - data/train_1/levels.parquet
      - data/train_1/storeys.json

  compute_features:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/compute_features.py data/train_1/levels.parquet data/train_1/storeys.json data/train_1/features.parquet
    deps:
      - stages/compute_features.py
      - src/orthobim/__init__.py
      - src/orthobim/errors.py
      - src/orthobim/features.py
      - src/orthobim/frame.py
      - src/orthobim/io.py
      - src/orthobim/pipeline.py
      - src/orthobim/preprocess.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/train_1/levels.parquet
      - data/train_1/storeys.json
    params:
      - compute_features
    outs:
      - data/train_1/features.parquet

  classify_points:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/classify_points.py data/train_1/features.parquet data/classifier/tree.joblib data/train_1/classified.parquet metrics/train_1/classify_points.json
    deps:
      - stages/classify_points.py
      - src/orthobim/__init__.py
      - src/orthobim/classify.py
      - src/orthobim/errors.py
      - src/orthobim/evaluate/__init__.py
      - src/orthobim/evaluate/classification.py
      - src/orthobim/io.py
      - src/orthobim/pipeline.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/train_1/features.parquet
      - data/classifier/tree.joblib
    params:
      - classify_points
    outs:
      - data/train_1/classified.parquet
      - metrics/train_1/classify_points.json:
          cache: false

  # Section 3.3.2: every point's space (Algorithm 1; the free space where the ceiling is missing)
  # and the room adjacency graph.
  parse_spaces:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/parse_spaces.py data/train_1/classified.parquet
      data/train_1/spaces.parquet data/train_1/adjacency.json data/train_1/spaces.png
      metrics/train_1/parse_spaces.json
    deps:
      - stages/parse_spaces.py
      - src/orthobim/__init__.py
      - src/orthobim/cluster.py
      - src/orthobim/errors.py
      - src/orthobim/frame.py
      - src/orthobim/io.py
      - src/orthobim/parallel.py
      - src/orthobim/pipeline.py
      - src/orthobim/plots.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - src/orthobim/spaces.py
      - data/train_1/classified.parquet
    params:
      - parse_spaces
      - parallel
    outs:
      - data/train_1/spaces.parquet
      - data/train_1/adjacency.json
      - metrics/train_1/parse_spaces.json:
          cache: false
    plots:
      - data/train_1/spaces.png

  # Section 3.4: geometry provision.
  extract_footprints:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/extract_footprints.py data/train_1/spaces.parquet data/train_1/footprints.geojson
    deps:
      - stages/extract_footprints.py
      - src/orthobim/__init__.py
      - src/orthobim/errors.py
      - src/orthobim/footprints.py
      - src/orthobim/frame.py
      - src/orthobim/io.py
      - src/orthobim/model.py
      - src/orthobim/pipeline.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/train_1/spaces.parquet
    params:
      - extract_footprints
    outs:
      - data/train_1/footprints.geojson

  place_floorplan:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/place_floorplan.py data/train_1/spaces.parquet data/train_1/footprints.geojson
      data/train_1/adjacency.json data/train_1/floorplan.geojson metrics/train_1/floorplan.json
    deps:
      - stages/place_floorplan.py
      - src/orthobim/__init__.py
      - src/orthobim/cluster.py
      - src/orthobim/errors.py
      - src/orthobim/floorplan.py
      - src/orthobim/footprints.py
      - src/orthobim/frame.py
      - src/orthobim/io.py
      - src/orthobim/model.py
      - src/orthobim/parallel.py
      - src/orthobim/pipeline.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - src/orthobim/spaces.py
      - data/train_1/spaces.parquet
      - data/train_1/footprints.geojson
      - data/train_1/adjacency.json
    params:
      - seed
      - place_floorplan
    outs:
      - data/train_1/floorplan.geojson
      - metrics/train_1/floorplan.json:
          cache: false

  fit_model:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/fit_model.py --name train_1 data/train_1/spaces.parquet data/train_1/floorplan.geojson
      data/train_1/storeys.json data/train_1/fitted_model.json data/train_1/model.geojson --picture data/train_1/plan.png
      --metrics metrics/train_1/fit_model.json
    deps:
      - stages/fit_model.py
      - src/orthobim/__init__.py
      - src/orthobim/errors.py
      - src/orthobim/fitting.py
      - src/orthobim/footprints.py
      - src/orthobim/frame.py
      - src/orthobim/io.py
      - src/orthobim/model.py
      - src/orthobim/pipeline.py
      - src/orthobim/plots.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/train_1/spaces.parquet
      - data/train_1/floorplan.geojson
      - data/train_1/storeys.json
    params:
      - fit_model
      - parse_spaces.cover_cell
      - parse_spaces.min_cover
    outs:
      - data/train_1/fitted_model.json
      - data/train_1/model.geojson
      - metrics/train_1/fit_model.json:
          cache: false
    plots:
      - data/train_1/plan.png

  # Doors and windows: gaps through each fitted wall that every face it shows a room shares,
  # bounded by the jambs, head and sill inside it; the model with them is model.json.
  detect_openings:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/detect_openings.py data/train_1/spaces.parquet data/train_1/fitted_model.json
      data/train_1/adjacency.json data/train_1/model.json data/train_1/adjacency_doors.json
      --metrics metrics/train_1/detect_openings.json --picture data/train_1/openings.png
    deps:
      - stages/detect_openings.py
      - src/orthobim/__init__.py
      - src/orthobim/errors.py
      - src/orthobim/fitting.py
      - src/orthobim/footprints.py
      - src/orthobim/frame.py
      - src/orthobim/io.py
      - src/orthobim/model.py
      - src/orthobim/openings.py
      - src/orthobim/openings_plots.py
      - src/orthobim/pipeline.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/train_1/spaces.parquet
      - data/train_1/fitted_model.json
      - data/train_1/adjacency.json
    params:
      - detect_openings
    outs:
      - data/train_1/model.json
      - data/train_1/adjacency_doors.json
      - metrics/train_1/detect_openings.json:
          cache: false
    plots:
      - data/train_1/openings.png

  # Every point's final class, from the model: points on a wall's face and on an open door's
  # leaf are wall, whatever their neighbourhood looked like to the classifier.
  label_points:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/label_points.py data/train_1/spaces.parquet data/train_1/model.json
      data/train_1/labelled.parquet --metrics metrics/train_1/label_points.json
    deps:
      - stages/label_points.py
      - src/orthobim/__init__.py
      - src/orthobim/errors.py
      - src/orthobim/frame.py
      - src/orthobim/io.py
      - src/orthobim/labelling.py
      - src/orthobim/model.py
      - src/orthobim/pipeline.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/train_1/spaces.parquet
      - data/train_1/model.json
    params:
      - label_points
    outs:
      - data/train_1/labelled.parquet
      - metrics/train_1/label_points.json:
          cache: false

  export_ifc:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/export_ifc.py data/train_1/model.json data/train_1/model.ifc --name train_1
      --picture data/train_1/model_3d.png --ids ids/orthobim_model.ids --ids-report metrics/train_1/ids.json
    deps:
      - stages/export_ifc.py
      - src/orthobim/__init__.py
      - src/orthobim/errors.py
      - src/orthobim/frame.py
      - src/orthobim/ifc.py
      - src/orthobim/ifc_render.py
      - src/orthobim/io.py
      - src/orthobim/model.py
      - src/orthobim/pipeline.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/train_1/model.json
      - ids/orthobim_model.ids
    params:
      - export_ifc
    outs:
      - data/train_1/model.ifc
      - metrics/train_1/ids.json:
          cache: false
    plots:
      - data/train_1/model_3d.png

  evaluate:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/evaluate.py --name train_1
      data/train_1/labelled.parquet metrics/train_1/classification.json data/train_1/confusion.png
      --spaces-json metrics/train_1/spaces.json
      --model data/train_1/model.json --raw data/raw/train_1 --model-json metrics/train_1/model.json
      --headline metrics/train_1/headline.json --ingest-json metrics/train_1/ingest.json --storeys data/train_1/storeys.json
      --openings-json metrics/train_1/openings.json
    deps:
      - stages/evaluate.py
      - src/orthobim/__init__.py
      - src/orthobim/errors.py
      - src/orthobim/evaluate/__init__.py
      - src/orthobim/evaluate/classification.py
      - src/orthobim/evaluate/headline.py
      - src/orthobim/evaluate/model.py
      - src/orthobim/evaluate/openings.py
      - src/orthobim/evaluate/settings.py
      - src/orthobim/evaluate/spaces.py
      - src/orthobim/frame.py
      - src/orthobim/io.py
      - src/orthobim/model.py
      - src/orthobim/pipeline.py
      - src/orthobim/plots.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/train_1/labelled.parquet
      - data/train_1/model.json
      - data/raw/train_1
      - metrics/train_1/ingest.json
      - data/train_1/storeys.json
    params:
      - sample_training.datasets
      - evaluate
    # The detail behind the headline: outs, not metrics, so that `dvc exp show` and
    # `dvc metrics diff` list the handful of numbers a user compares, not hundreds.
    outs:
      - metrics/train_1/classification.json:
          cache: false
      - metrics/train_1/spaces.json:
          cache: false
      - metrics/train_1/model.json:
          cache: false
      - metrics/train_1/openings.json:
          cache: false
    metrics:
      - metrics/train_1/headline.json:
          cache: false
    plots:
      - data/train_1/confusion.png

  # Section 5.1, Table 12: the comparison method of [32] (RANSAC planes, DBSCAN faces, Manhattan
  # boxes) on the same classified wall points, scored as evaluate scores ours:
  # `dvc metrics diff` shows metrics/NAME/baseline.json beside metrics/NAME/model.json.
  baseline:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/baseline.py --name train_1 data/train_1/classified.parquet data/train_1/storeys.json
      data/train_1/baseline_model.json --picture data/train_1/baseline_plan.png --metrics metrics/train_1/baseline_fit.json
    deps:
      - stages/baseline.py
      - src/orthobim/__init__.py
      - src/orthobim/baseline.py
      - src/orthobim/cluster.py
      - src/orthobim/errors.py
      - src/orthobim/frame.py
      - src/orthobim/io.py
      - src/orthobim/model.py
      - src/orthobim/pipeline.py
      - src/orthobim/plots.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/train_1/classified.parquet
      - data/train_1/storeys.json
    params:
      - seed
      - baseline
    outs:
      - data/train_1/baseline_model.json
      - metrics/train_1/baseline_fit.json:
          cache: false
    plots:
      - data/train_1/baseline_plan.png

  evaluate_baseline:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/evaluate_baseline.py --name train_1
      data/train_1/baseline_model.json data/raw/train_1 metrics/train_1/baseline_scores.json
      --headline metrics/train_1/baseline.json
    deps:
      - stages/evaluate_baseline.py
      - src/orthobim/__init__.py
      - src/orthobim/errors.py
      - src/orthobim/evaluate/__init__.py
      - src/orthobim/evaluate/headline.py
      - src/orthobim/evaluate/model.py
      - src/orthobim/evaluate/settings.py
      - src/orthobim/frame.py
      - src/orthobim/io.py
      - src/orthobim/model.py
      - src/orthobim/pipeline.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/train_1/baseline_model.json
      - data/raw/train_1
    params:
      - sample_training.datasets
      - evaluate
    outs:
      - metrics/train_1/baseline_scores.json:
          cache: false
    metrics:
      - metrics/train_1/baseline.json:
          cache: false
