"""Doors and windows scored against the reference model: matched one to one, then their errors.

Walls are paired by the rule :mod:`orthobim.evaluate.model` matches them by, applied where the
opening is: collinear pieces are merged in both models, and a fitted opening may match a
reference one only if its wall is parallel to the reference wall (``match_angle_deg``) and the
fitted opening lies in the reference wall's rectangle grown by the widest buffer. Not the
walls' one-to-one assignment, nor both of a wall's ends in the rectangle: where the two
models split a wall differently (a fitted corridor wall running past a junction the reference
cuts it at, a wall fitted in two pieces), the doors in it are still that wall's. Within such
a pair of walls a fitted opening is a candidate for a reference one of the same kind
when their centres (on the centre-lines, in plan) lie within ``opening_centre`` and their
widths differ by at most ``opening_width``; the pairs are chosen one to one by the smallest
total centre distance (:func:`scipy.optimize.linear_sum_assignment`). Per kind: precision
(matched over found), recall (matched over reference), F1, and the mean absolute errors of
width, sill and head height of the matched pairs.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from orthobim.evaluate.model import _in_frame, _prepare, _sine
from orthobim.model import BuildingModel, Opening, as_model, read_model

KINDS = Opening.KINDS


def _centres(model: BuildingModel) -> list[dict]:
    """Every opening with its centre in plan (world, on its wall's centre-line) and its wall's storey."""
    walls = {w.id: w for w in model.walls}
    out = []
    for k, o in enumerate(model.openings):
        w = walls[o.wall]
        start, end = np.asarray(w.start, dtype=np.float64), np.asarray(w.end, dtype=np.float64)
        length = float(np.hypot(*(end - start)))
        d = (end - start) / length if length > 0 else np.array([1.0, 0.0])
        out.append({"index": k, "id": o.extra.get("id", f"{o.wall}/{k}"), "wall": o.wall, "storey": w.storey,
                    "kind": o.kind, "centre": start + o.position * d, "width": o.width, "sill": o.sill,
                    "head": o.head})
    return out


def opening_pairs(reference: BuildingModel | Mapping, result: BuildingModel | Mapping, *, settings) -> list[dict]:
    """One row per reference opening (matched or not), then one per unmatched result opening.

    ``settings`` is the evaluate stage's :class:`~orthobim.evaluate.settings.Evaluate`: its
    wall matching tolerances (the widest of ``buffers``, ``match_angle_deg``, ``merge_*``) and ``opening_centre``,
    ``opening_width`` (metres). Each row: ``kind``, ``reference`` and ``result`` (opening ids
    or None), ``matched``, and for matched rows ``d_centre`` (plan distance, metres) and the
    signed errors result minus reference ``d_width``, ``d_sill``, ``d_head`` (metres).
    """
    reference, result = as_model(reference, "reference"), as_model(result, "result")
    tolerances = dict(match_angle_deg=settings.match_angle_deg, min_coverage=settings.min_coverage,
                      assignment="hungarian", merge_angle_deg=settings.merge_angle_deg,
                      merge_offset_fraction=settings.merge_offset_fraction, merge_gap=settings.merge_gap,
                      merge_thickness=None, min_length=1e-3)
    ref_walls, res_walls, _ = _prepare(reference, result, tolerances)
    buffer = max(settings.buffers)
    ref_wall = {piece: w for w in ref_walls for piece in w["merged_from"]}
    res_wall = {piece: w for w in res_walls for piece in w["merged_from"]}

    def on(r: dict, f: dict) -> bool:
        """Whether result opening f's wall lies along r's reference wall where f is (parallel, f within the buffer)."""
        rw, fw = ref_wall.get(r["wall"]), res_wall.get(f["wall"])
        if rw is None or fw is None:
            return False
        unit = [(w["end"] - w["start"]) / np.hypot(*(w["end"] - w["start"])) for w in (rw, fw)]
        if _sine(unit[0][None], unit[1][None])[0] > np.sin(np.radians(settings.match_angle_deg)):
            return False
        along, across = _in_frame(f["centre"][None], rw["start"], unit[0][None])
        length = float(np.hypot(*(rw["end"] - rw["start"])))
        return bool(-buffer <= along[0] <= length + buffer and abs(across[0]) <= buffer)

    ref_open, res_open = _centres(reference), _centres(result)
    out = []
    for kind in KINDS:
        ref = [o for o in ref_open if o["kind"] == kind]
        res = [o for o in res_open if o["kind"] == kind]
        cost = np.full((len(ref), len(res)), np.inf)
        for a, r in enumerate(ref):
            for b, f in enumerate(res):
                if r["storey"] != f["storey"] or not on(r, f):
                    continue
                dc = float(np.hypot(*(f["centre"] - r["centre"])))
                if dc <= settings.opening_centre and abs(f["width"] - r["width"]) <= settings.opening_width:
                    cost[a, b] = dc
        chosen = {}
        if np.isfinite(cost).any():
            big = 1.0 + 2.0 * float(np.nansum(np.where(np.isfinite(cost), cost, 0.0)))
            rr, cc = linear_sum_assignment(np.where(np.isfinite(cost), cost, big))
            chosen = {int(a): int(b) for a, b in zip(rr, cc) if np.isfinite(cost[a, b])}
        for a, r in enumerate(ref):
            row = {"kind": kind, "reference": r["id"], "result": None, "matched": False,
                   "d_centre": None, "d_width": None, "d_sill": None, "d_head": None}
            if a in chosen:
                f = res[chosen[a]]
                row.update(result=f["id"], matched=True, d_centre=float(cost[a, chosen[a]]),
                           d_width=f["width"] - r["width"], d_sill=f["sill"] - r["sill"], d_head=f["head"] - r["head"])
            out.append(row)
        out.extend({"kind": kind, "reference": None, "result": f["id"], "matched": False, "d_centre": None,
                    "d_width": None, "d_sill": None, "d_head": None}
                   for b, f in enumerate(res) if b not in set(chosen.values()))
    return out


def _scores(rows: list[dict]) -> dict:
    n_ref = sum(r["reference"] is not None for r in rows)
    n_res = sum(r["result"] is not None for r in rows)
    matched = [r for r in rows if r["matched"]]
    precision = len(matched) / n_res if n_res else None
    recall = len(matched) / n_ref if n_ref else None
    f1 = (2 * precision * recall / (precision + recall) if precision is not None and recall is not None
          and precision + recall > 0 else (0.0 if precision is not None and recall is not None else None))

    def mae(key):
        return float(np.mean([abs(r[key]) for r in matched])) if matched else None

    return {"n_reference": n_ref, "n_result": n_res, "n_matched": len(matched), "precision": precision,
            "recall": recall, "f1": f1, "width": mae("d_width"), "sill": mae("d_sill"), "head": mae("d_head"),
            "centre": mae("d_centre")}


def evaluate_openings(reference: BuildingModel | Mapping, result: BuildingModel | Mapping, *, settings) -> dict:
    """Precision, recall, F1 and mean absolute errors (metres) of doors and windows, per kind.

    Returns
    -------
    dict
        ``door`` and ``window``: ``n_reference``, ``n_result``, ``n_matched``, ``precision``,
        ``recall``, ``f1`` (None where there is nothing to divide by), the mean absolute
        errors ``width``, ``sill``, ``head`` and ``centre`` (metres; None when nothing
        matched); ``pairs``: :func:`opening_pairs`' rows; ``tolerances``.
    """
    rows = opening_pairs(reference, result, settings=settings)
    out = {kind: _scores([r for r in rows if r["kind"] == kind]) for kind in KINDS}
    out["pairs"] = rows
    out["tolerances"] = {"centre": settings.opening_centre, "width": settings.opening_width,
                         "wall_buffer": max(settings.buffers)}
    return out


def opening_scores(model: BuildingModel, reference_file: str | Path | None, *, name: str, settings) -> dict:
    """metrics/NAME/openings.json: the model's counts and, where there is a reference, :func:`evaluate_openings`."""
    result = {"dataset": name, "n_doors": sum(o.kind == "door" for o in model.openings),
              "n_windows": sum(o.kind == "window" for o in model.openings)}
    result["has_reference"] = bool(reference_file is not None and Path(reference_file).is_file())
    if result["has_reference"]:
        result.update(evaluate_openings(read_model(reference_file), model, settings=settings))
    return result


def openings_from_instances(model: BuildingModel, xyz: np.ndarray, kinds: np.ndarray, instances: np.ndarray, *,
                            max_distance: float, trim: float) -> BuildingModel:
    """``model`` with reference openings made from labelled object instances (an S3DIS scan's doors and windows).

    A scan labelled per object (S3DIS: class ``door`` or ``window``, and an instance id) says
    where its openings are but not in which wall: each instance goes to the model's wall its
    points lie nearest (median distance from its box, in plan; at most
    ``max_distance``, the instance's points at least half along the wall), its width the span of
    its points along that wall and its sill and head their heights above the wall's base, each
    between the ``trim`` and ``1 - trim`` quantiles (a frame's stray points). A door's sill is 0.
    Scoring the model's own openings against these (:func:`evaluate_openings`) measures the
    openings alone: the walls are the same.

    Parameters
    ----------
    model : BuildingModel
        The fitted model (world coordinates, as ``xyz``).
    xyz : ndarray of shape (n, 3)
    kinds : ndarray of shape (n,) of str
        ``"door"``, ``"window"``, or anything else for the points of neither.
    instances : ndarray of shape (n,)
        The object each point belongs to.
    max_distance, trim : float
        Metres; a fraction.
    """
    from dataclasses import replace

    xyz = np.asarray(xyz, dtype=np.float64)
    kinds, instances = np.asarray(kinds), np.asarray(instances)
    out = []
    for kind in KINDS:
        for instance in np.unique(instances[kinds == kind]):
            pts = xyz[(kinds == kind) & (instances == instance)]
            best = None
            for w in model.walls:
                start, end = np.asarray(w.start, dtype=np.float64), np.asarray(w.end, dtype=np.float64)
                length = float(np.hypot(*(end - start)))
                if length <= 0:
                    continue
                along, across = _in_frame(pts[:, :2], start, ((end - start) / length)[None])
                if np.mean((along >= 0) & (along <= length)) < 0.5:
                    continue
                # from the wall's faces, not its centre-line: the assignment must not hang on the thickness fitted
                distance = float(np.median(np.maximum(np.abs(across) - w.thickness / 2.0, 0.0)))
                if distance <= max_distance and (best is None or distance < best[0]):
                    best = (distance, w, along)
            if best is None:
                continue
            _, w, along = best
            a0, a1 = np.quantile(along, [trim, 1.0 - trim])
            z0, z1 = np.quantile(pts[:, 2], [trim, 1.0 - trim]) - (w.base if w.base is not None else 0.0)
            out.append(Opening(wall=w.id, kind=kind, position=float(a0 + a1) / 2, width=float(a1 - a0),
                               sill=0.0 if kind == "door" else float(z0), head=float(z1),
                               extra={"id": f"{kind} {instance}"}))
    return replace(model, openings=tuple(out))
