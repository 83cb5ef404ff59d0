# The stages of dataset demo, written from pipelines/dataset.yaml by `orthobim add` or
# `python scripts/stage_deps.py`: edit the template and rerun that, not this file.

stages:
  # Any scan format to the canonical point table (float64 metres, ground truth if any).
  ingest:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/ingest.py --name demo data/raw/demo data/demo/points.parquet metrics/demo/ingest.json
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
      - data/raw/demo
    params:
      - datasets.demo
    outs:
      - data/demo/points.parquet
      - metrics/demo/ingest.json:
          cache: false

  subsample:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/subsample.py data/demo/points.parquet data/demo/subsampled.parquet metrics/demo/subsample.json
    deps:
      - stages/subsample.py
      - src/orthobim/__init__.py
      - src/orthobim/errors.py
      - src/orthobim/io.py
      - src/orthobim/pipeline.py
      - src/orthobim/preprocess.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/demo/points.parquet
    params:
      - subsample
    outs:
      - data/demo/subsampled.parquet
      - metrics/demo/subsample.json:
          cache: false

  remove_noise:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/remove_noise.py data/demo/subsampled.parquet data/demo/denoised.parquet metrics/demo/remove_noise.json
    deps:
      - stages/remove_noise.py
      - src/orthobim/__init__.py
      - src/orthobim/errors.py
      - src/orthobim/io.py
      - src/orthobim/pipeline.py
      - src/orthobim/preprocess.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/demo/subsampled.parquet
    params:
      - remove_noise
    outs:
      - data/demo/denoised.parquet
      - metrics/demo/remove_noise.json:
          cache: false

  separate_levels:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/separate_levels.py data/demo/denoised.parquet data/demo/levels.parquet data/demo/storeys.json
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
      - data/demo/denoised.parquet
    params:
      - separate_levels
    outs:
      - data/demo/levels.parquet
      - data/demo/storeys.json

  compute_features:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/compute_features.py data/demo/levels.parquet data/demo/storeys.json data/demo/features.parquet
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
      - data/demo/levels.parquet
      - data/demo/storeys.json
    params:
      - compute_features
    outs:
      - data/demo/features.parquet

  classify_points:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/classify_points.py data/demo/features.parquet data/classifier/tree.joblib data/demo/classified.parquet metrics/demo/classify_points.json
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
      - data/demo/features.parquet
      - data/classifier/tree.joblib
    params:
      - classify_points
    outs:
      - data/demo/classified.parquet
      - metrics/demo/classify_points.json:
          cache: false

  # Section 3.3.2: every point's space (Algorithm 1; the free space where the ceiling is missing)
  # and the room adjacency graph.
  parse_spaces:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/parse_spaces.py data/demo/classified.parquet
      data/demo/spaces.parquet data/demo/adjacency.json data/demo/spaces.png
      metrics/demo/parse_spaces.json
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
      - data/demo/classified.parquet
    params:
      - parse_spaces
      - parallel
    outs:
      - data/demo/spaces.parquet
      - data/demo/adjacency.json
      - metrics/demo/parse_spaces.json:
          cache: false
    plots:
      - data/demo/spaces.png

  # Section 3.4: geometry provision.
  extract_footprints:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/extract_footprints.py data/demo/spaces.parquet data/demo/footprints.geojson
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
      - data/demo/spaces.parquet
    params:
      - extract_footprints
    outs:
      - data/demo/footprints.geojson

  place_floorplan:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/place_floorplan.py data/demo/spaces.parquet data/demo/footprints.geojson
      data/demo/adjacency.json data/demo/floorplan.geojson metrics/demo/floorplan.json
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
      - data/demo/spaces.parquet
      - data/demo/footprints.geojson
      - data/demo/adjacency.json
    params:
      - seed
      - place_floorplan
    outs:
      - data/demo/floorplan.geojson
      - metrics/demo/floorplan.json:
          cache: false

  fit_model:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/fit_model.py --name demo data/demo/spaces.parquet data/demo/floorplan.geojson
      data/demo/storeys.json data/demo/fitted_model.json data/demo/model.geojson --picture data/demo/plan.png
      --metrics metrics/demo/fit_model.json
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
      - data/demo/spaces.parquet
      - data/demo/floorplan.geojson
      - data/demo/storeys.json
    params:
      - fit_model
      - parse_spaces.cover_cell
      - parse_spaces.min_cover
    outs:
      - data/demo/fitted_model.json
      - data/demo/model.geojson
      - metrics/demo/fit_model.json:
          cache: false
    plots:
      - data/demo/plan.png

  # Doors and windows: gaps through each fitted wall that every face it shows a room shares,
  # bounded by the jambs, head and sill inside it; the model with them is model.json.
  detect_openings:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/detect_openings.py data/demo/spaces.parquet data/demo/fitted_model.json
      data/demo/adjacency.json data/demo/model.json data/demo/adjacency_doors.json
      --metrics metrics/demo/detect_openings.json --picture data/demo/openings.png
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
      - data/demo/spaces.parquet
      - data/demo/fitted_model.json
      - data/demo/adjacency.json
    params:
      - detect_openings
    outs:
      - data/demo/model.json
      - data/demo/adjacency_doors.json
      - metrics/demo/detect_openings.json:
          cache: false
    plots:
      - data/demo/openings.png

  # Every point's final class, from the model: points on a wall's face and on an open door's
  # leaf are wall, whatever their neighbourhood looked like to the classifier.
  label_points:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/label_points.py data/demo/spaces.parquet data/demo/model.json
      data/demo/labelled.parquet --metrics metrics/demo/label_points.json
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
      - data/demo/spaces.parquet
      - data/demo/model.json
    params:
      - label_points
    outs:
      - data/demo/labelled.parquet
      - metrics/demo/label_points.json:
          cache: false

  export_ifc:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/export_ifc.py data/demo/model.json data/demo/model.ifc --name demo
      --picture data/demo/model_3d.png --ids ids/orthobim_model.ids --ids-report metrics/demo/ids.json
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
      - data/demo/model.json
      - ids/orthobim_model.ids
    params:
      - export_ifc
    outs:
      - data/demo/model.ifc
      - metrics/demo/ids.json:
          cache: false
    plots:
      - data/demo/model_3d.png

  evaluate:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/evaluate.py --name demo
      data/demo/labelled.parquet metrics/demo/classification.json data/demo/confusion.png
      --spaces-json metrics/demo/spaces.json
      --model data/demo/model.json --raw data/raw/demo --model-json metrics/demo/model.json
      --headline metrics/demo/headline.json --ingest-json metrics/demo/ingest.json --storeys data/demo/storeys.json
      --openings-json metrics/demo/openings.json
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
      - data/demo/labelled.parquet
      - data/demo/model.json
      - data/raw/demo
      - metrics/demo/ingest.json
      - data/demo/storeys.json
    params:
      - sample_training.datasets
      - evaluate
    # The detail behind the headline: outs, not metrics, so that `dvc exp show` and
    # `dvc metrics diff` list the handful of numbers a user compares, not hundreds.
    outs:
      - metrics/demo/classification.json:
          cache: false
      - metrics/demo/spaces.json:
          cache: false
      - metrics/demo/model.json:
          cache: false
      - metrics/demo/openings.json:
          cache: false
    metrics:
      - metrics/demo/headline.json:
          cache: false
    plots:
      - data/demo/confusion.png

  # Section 5.1, Table 12: the comparison method of [32] (RANSAC planes, DBSCAN faces, Manhattan
  # boxes) on the same classified wall points, scored as evaluate scores ours:
  # `dvc metrics diff` shows metrics/NAME/baseline.json beside metrics/NAME/model.json.
  baseline:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/baseline.py --name demo data/demo/classified.parquet data/demo/storeys.json
      data/demo/baseline_model.json --picture data/demo/baseline_plan.png --metrics metrics/demo/baseline_fit.json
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
      - data/demo/classified.parquet
      - data/demo/storeys.json
    params:
      - seed
      - baseline
    outs:
      - data/demo/baseline_model.json
      - metrics/demo/baseline_fit.json:
          cache: false
    plots:
      - data/demo/baseline_plan.png

  evaluate_baseline:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/evaluate_baseline.py --name demo
      data/demo/baseline_model.json data/raw/demo metrics/demo/baseline_scores.json
      --headline metrics/demo/baseline.json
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
      - data/demo/baseline_model.json
      - data/raw/demo
    params:
      - sample_training.datasets
      - evaluate
    outs:
      - metrics/demo/baseline_scores.json:
          cache: false
    metrics:
      - metrics/demo/baseline.json:
          cache: false
