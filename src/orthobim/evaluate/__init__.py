"""Scores of the pipeline's results against ground truth (section 4 of the paper).

One module per kind of result, in pipeline order; every function takes plain arrays, tables
or model dicts and returns JSON-ready dicts (Python numbers, ``None`` where a score is
undefined), so a stage writes them with :func:`orthobim.io.write_json` unchanged.

- :mod:`~orthobim.evaluate.classification`: precision, recall, F1, overall accuracy (Tables 1, 4-6).
- :mod:`~orthobim.evaluate.spaces`: space counts and the Rand Index (Table 7).
- :mod:`~orthobim.evaluate.model`: buffered wall matching and parameter errors, room IoU (Tables 9-11).

The stage's settings are in :mod:`~orthobim.evaluate.settings` and the package itself holds
nothing: importing one kind of score (the classifier imports
:mod:`~orthobim.evaluate.classification`) loads neither the others nor the settings, so a
change to the model's scoring, or a new evaluation setting, does not rerun the classifier's
stages.
"""
