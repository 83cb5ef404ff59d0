"""Scores of the pipeline's results against ground truth (section 4 of the paper).

One module per kind of result, in pipeline order; every function takes plain arrays, tables
or model dicts and returns JSON-ready dicts (Python numbers, ``None`` where a score is
undefined), so a stage writes them with :func:`orthobim.io.write_json` unchanged.

- :mod:`~orthobim.evaluate.classification`: precision, recall, F1, overall accuracy (Tables 1, 4-6).
- :mod:`~orthobim.evaluate.spaces`: space counts and the Rand Index (Table 7).
- :mod:`~orthobim.evaluate.model`: buffered wall matching and parameter errors, room IoU (Tables 9-11).

The package itself holds only the stage's settings: importing one kind of score (the
classifier imports :mod:`~orthobim.evaluate.classification`) does not load the others, so a
change to the model's scoring does not rerun the classifier's stages.
"""

from dataclasses import dataclass

from orthobim.settings import Settings, names, number, numbers


@dataclass(frozen=True)
class Evaluate(Settings):
    """Settings of the ``evaluate`` stage (params group ``evaluate``).

    Parameters
    ----------
    training_datasets : tuple of str
        The classifier's training datasets (``sample_training.datasets``): their scores are
        flagged as optimistic.
    buffers : tuple of float, metres
        Wall matching buffers around the reference centre-lines (the paper's 5, 10, 20 cm).
    match_angle_deg : float, degrees
        A matched wall is parallel to its reference within this.
    min_coverage : float, fraction in [0, 1]
        And covers at least this fraction of it (0: any piece inside the buffer).
    merge_angle_deg : float, degrees
        Collinear pieces of a wall are merged before matching, in both models, within this angle.
    merge_offset_fraction : float
        Within this fraction of the thinner wall's thickness across.
    merge_gap : float, metres
        And this gap along.
    """

    GROUP = "evaluate"

    training_datasets: tuple = names(param="sample_training.datasets")
    buffers: tuple = numbers(low=0, low_open=True, unit="m")
    match_angle_deg: float = number(low=0, high=90, high_open=True, unit="deg")
    min_coverage: float = number(low=0, high=1)
    merge_angle_deg: float = number(low=0, high=90, high_open=True, unit="deg")
    merge_offset_fraction: float = number(low=0)
    merge_gap: float = number(low=0, unit="m")

    def validate(self, fail):
        if not self.buffers:
            raise fail("buffers", "must list at least one buffer (metres)")


__all__ = ["Evaluate"]
