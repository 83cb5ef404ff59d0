# The stages of one dataset, from its raw scan to its IFC and its scores (its report is in the
# project's dvc.yaml). Never run as it is: `orthobim add` and `python scripts/stage_deps.py` write
# it out as pipelines/NAME/dvc.yaml for every dataset NAME in params.yaml, ${key} the name.
# Why a file per dataset: after every stage it runs, DVC rereads and rewrites the whole dvc.lock
# that holds the stage, and with seven datasets' stages in one lock that cost 3.7 s a stage.
# Every stage runs in the project folder (wdir), so its paths and params.yaml are the project's.
# Edit this template, not a pipelines/NAME/dvc.yaml.

stages:
  # Any scan format to the canonical point table (float64 metres, ground truth if any).
  ingest:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/ingest.py --name ${key} data/raw/${key} data/${key}/points.parquet metrics/${key}/ingest.json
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
      - data/raw/${key}
    params:
      - datasets.${key}
    outs:
      - data/${key}/points.parquet
      - metrics/${key}/ingest.json:
          cache: false

  subsample:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/subsample.py data/${key}/points.parquet data/${key}/subsampled.parquet metrics/${key}/subsample.json
    deps:
      - stages/subsample.py
      - src/orthobim/__init__.py
      - src/orthobim/errors.py
      - src/orthobim/io.py
      - src/orthobim/pipeline.py
      - src/orthobim/preprocess.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/${key}/points.parquet
    params:
      - subsample
    outs:
      - data/${key}/subsampled.parquet
      - metrics/${key}/subsample.json:
          cache: false

  remove_noise:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/remove_noise.py data/${key}/subsampled.parquet data/${key}/denoised.parquet metrics/${key}/remove_noise.json
    deps:
      - stages/remove_noise.py
      - src/orthobim/__init__.py
      - src/orthobim/errors.py
      - src/orthobim/io.py
      - src/orthobim/pipeline.py
      - src/orthobim/preprocess.py
      - src/orthobim/schema.py
      - src/orthobim/settings.py
      - data/${key}/subsampled.parquet
    params:
      - remove_noise
    outs:
      - data/${key}/denoised.parquet
      - metrics/${key}/remove_noise.json:
          cache: false

  separate_levels:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/separate_levels.py data/${key}/denoised.parquet data/${key}/levels.parquet data/${key}/storeys.json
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
      - data/${key}/denoised.parquet
    params:
      - separate_levels
    outs:
      - data/${key}/levels.parquet
      - data/${key}/storeys.json

  compute_features:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/compute_features.py data/${key}/levels.parquet data/${key}/storeys.json data/${key}/features.parquet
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
      - data/${key}/levels.parquet
      - data/${key}/storeys.json
    params:
      - compute_features
    outs:
      - data/${key}/features.parquet

  classify_points:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/classify_points.py data/${key}/features.parquet data/classifier/tree.joblib data/${key}/classified.parquet metrics/${key}/classify_points.json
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
      - data/${key}/features.parquet
      - data/classifier/tree.joblib
    params:
      - classify_points
    outs:
      - data/${key}/classified.parquet
      - metrics/${key}/classify_points.json:
          cache: false

  # Section 3.3.2: every point's space (Algorithm 1; the free space where the ceiling is missing)
  # and the room adjacency graph.
  parse_spaces:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/parse_spaces.py data/${key}/classified.parquet
      data/${key}/spaces.parquet data/${key}/adjacency.json data/${key}/spaces.png
      metrics/${key}/parse_spaces.json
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
      - data/${key}/classified.parquet
    params:
      - parse_spaces
      - parallel
    outs:
      - data/${key}/spaces.parquet
      - data/${key}/adjacency.json
      - metrics/${key}/parse_spaces.json:
          cache: false
    plots:
      - data/${key}/spaces.png

  # Section 3.4: geometry provision.
  extract_footprints:
    wdir: ../..
    cmd: PYTHONPATH=src python stages/extract_footprints.py data/${key}/spaces.parquet data/${key}/footprints.geojson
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
      - data/${key}/spaces.parquet
    params:
      - extract_footprints
    outs:
      - data/${key}/footprints.geojson

  place_floorplan:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/place_floorplan.py data/${key}/spaces.parquet data/${key}/footprints.geojson
      data/${key}/adjacency.json data/${key}/floorplan.geojson metrics/${key}/floorplan.json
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
      - data/${key}/spaces.parquet
      - data/${key}/footprints.geojson
      - data/${key}/adjacency.json
    params:
      - seed
      - place_floorplan
    outs:
      - data/${key}/floorplan.geojson
      - metrics/${key}/floorplan.json:
          cache: false

  fit_model:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/fit_model.py --name ${key} data/${key}/spaces.parquet data/${key}/floorplan.geojson
      data/${key}/storeys.json data/${key}/fitted_model.json data/${key}/model.geojson --picture data/${key}/plan.png
      --metrics metrics/${key}/fit_model.json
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
      - data/${key}/spaces.parquet
      - data/${key}/floorplan.geojson
      - data/${key}/storeys.json
    params:
      - fit_model
      - parse_spaces.cover_cell
      - parse_spaces.min_cover
    outs:
      - data/${key}/fitted_model.json
      - data/${key}/model.geojson
      - metrics/${key}/fit_model.json:
          cache: false
    plots:
      - data/${key}/plan.png

  # Doors and windows: gaps through each fitted wall that every face it shows a room shares,
  # bounded by the jambs, head and sill inside it; the model with them is model.json.
  detect_openings:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/detect_openings.py data/${key}/spaces.parquet data/${key}/fitted_model.json
      data/${key}/adjacency.json data/${key}/model.json data/${key}/adjacency_doors.json
      --metrics metrics/${key}/detect_openings.json --picture data/${key}/openings.png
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
      - data/${key}/spaces.parquet
      - data/${key}/fitted_model.json
      - data/${key}/adjacency.json
    params:
      - detect_openings
    outs:
      - data/${key}/model.json
      - data/${key}/adjacency_doors.json
      - metrics/${key}/detect_openings.json:
          cache: false
    plots:
      - data/${key}/openings.png

  # Every point's final class, from the model: points on a wall's face and on an open door's
  # leaf are wall, whatever their neighbourhood looked like to the classifier.
  label_points:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/label_points.py data/${key}/spaces.parquet data/${key}/model.json
      data/${key}/labelled.parquet --metrics metrics/${key}/label_points.json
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
      - data/${key}/spaces.parquet
      - data/${key}/model.json
    params:
      - label_points
    outs:
      - data/${key}/labelled.parquet
      - metrics/${key}/label_points.json:
          cache: false

  export_ifc:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/export_ifc.py data/${key}/model.json data/${key}/model.ifc --name ${key}
      --picture data/${key}/model_3d.png --ids ids/orthobim_model.ids --ids-report metrics/${key}/ids.json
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
      - data/${key}/model.json
      - ids/orthobim_model.ids
    params:
      - export_ifc
    outs:
      - data/${key}/model.ifc
      - metrics/${key}/ids.json:
          cache: false
    plots:
      - data/${key}/model_3d.png

  evaluate:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/evaluate.py --name ${key}
      data/${key}/labelled.parquet metrics/${key}/classification.json data/${key}/confusion.png
      --spaces-json metrics/${key}/spaces.json
      --model data/${key}/model.json --raw data/raw/${key} --model-json metrics/${key}/model.json
      --headline metrics/${key}/headline.json --ingest-json metrics/${key}/ingest.json --storeys data/${key}/storeys.json
      --openings-json metrics/${key}/openings.json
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
      - data/${key}/labelled.parquet
      - data/${key}/model.json
      - data/raw/${key}
      - metrics/${key}/ingest.json
      - data/${key}/storeys.json
    params:
      - sample_training.datasets
      - evaluate
    # The detail behind the headline: outs, not metrics, so that `dvc exp show` and
    # `dvc metrics diff` list the handful of numbers a user compares, not hundreds.
    outs:
      - metrics/${key}/classification.json:
          cache: false
      - metrics/${key}/spaces.json:
          cache: false
      - metrics/${key}/model.json:
          cache: false
      - metrics/${key}/openings.json:
          cache: false
    metrics:
      - metrics/${key}/headline.json:
          cache: false
    plots:
      - data/${key}/confusion.png

  # Section 5.1, Table 12: the comparison method of [32] (RANSAC planes, DBSCAN faces, Manhattan
  # boxes) on the same classified wall points, scored as evaluate scores ours:
  # `dvc metrics diff` shows metrics/NAME/baseline.json beside metrics/NAME/model.json.
  baseline:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/baseline.py --name ${key} data/${key}/classified.parquet data/${key}/storeys.json
      data/${key}/baseline_model.json --picture data/${key}/baseline_plan.png --metrics metrics/${key}/baseline_fit.json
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
      - data/${key}/classified.parquet
      - data/${key}/storeys.json
    params:
      - seed
      - baseline
    outs:
      - data/${key}/baseline_model.json
      - metrics/${key}/baseline_fit.json:
          cache: false
    plots:
      - data/${key}/baseline_plan.png

  evaluate_baseline:
    wdir: ../..
    cmd: >-
      PYTHONPATH=src python stages/evaluate_baseline.py --name ${key}
      data/${key}/baseline_model.json data/raw/${key} metrics/${key}/baseline_scores.json
      --headline metrics/${key}/baseline.json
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
      - data/${key}/baseline_model.json
      - data/raw/${key}
    params:
      - sample_training.datasets
      - evaluate
    outs:
      - metrics/${key}/baseline_scores.json:
          cache: false
    metrics:
      - metrics/${key}/baseline.json:
          cache: false
