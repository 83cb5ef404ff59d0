"""Settings of the ``evaluate`` stage (params group ``evaluate``)."""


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
    room_iou : float, in (0, 1]
        A reference room counts as found when a result space overlaps it with at least this IoU.
    face_tolerance : float, metres
        An exterior wall's interior face counts as right within this of the reference's.
    opening_centre : float, metres
        A door or window matches a reference one of its kind whose centre is within this (in
        plan), in walls matched at the widest buffer (:mod:`orthobim.evaluate.openings`).
    opening_width : float, metres
        And whose width differs by at most this.
    """

    GROUP = "evaluate"

    training_datasets: tuple = names(param="sample_training.datasets")
    buffers: tuple = numbers(low=0, low_open=True, unit="m")
    match_angle_deg: float = number(low=0, high=90, high_open=True, unit="deg")
    min_coverage: float = number(low=0, high=1)
    merge_angle_deg: float = number(low=0, high=90, high_open=True, unit="deg")
    merge_offset_fraction: float = number(low=0)
    merge_gap: float = number(low=0, unit="m")
    room_iou: float = number(low=0, low_open=True, high=1)
    face_tolerance: float = number(low=0, low_open=True, unit="m")
    opening_centre: float = number(low=0, low_open=True, unit="m")
    opening_width: float = number(low=0, low_open=True, unit="m")

    def validate(self, fail):
        if not self.buffers:
            raise fail("buffers", "must list at least one buffer (metres)")


@dataclass(frozen=True)
class EvaluateBaseline(Evaluate):
    """Settings of the ``evaluate_baseline`` stage: ``evaluate``'s own (params group ``evaluate``).

    The baseline's model (section 5.1, :mod:`orthobim.baseline`) is scored with exactly the
    tolerances ours is, so Table 12's two rows compare the methods and nothing else; its
    metrics say ``trained_on`` as the classification's do, since the baseline works on the
    classifier's wall points.
    """


# the same fields, documented once, in Evaluate
EvaluateBaseline.__doc__ += "\n" + Evaluate.__doc__[Evaluate.__doc__.index("    Parameters"):]

__all__ = ["Evaluate", "EvaluateBaseline"]
