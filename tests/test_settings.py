"""Every stage's settings are checked before any work: one line naming ``group.key``, exit 2.

A bad value in params.yaml (an unknown or missing key, a wrong type, a value out of range or not
among the choices) raises :class:`~orthobim.errors.ParamsError` when the stage builds its
settings, with the file, the dotted name, the value and what is allowed; the stage scripts turn
it into one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import copy
import dataclasses
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from conftest import settings
from orthobim.datasets import stage_definitions
from orthobim.errors import ParamsError
from orthobim.fitting import FitModel
from orthobim.registry import STAGES, settings_class
from orthobim.settings import Settings

ROOT = Path(__file__).resolve().parents[1]
PARAMS = yaml.safe_load((ROOT / "params.yaml").read_text(encoding="utf-8"))
DVC = {"stages": stage_definitions(ROOT)}  # dvc.yaml and the template of every dataset's stages
#: The item a per-item stage is checked for: the first of its foreach list.
ITEM = {"synthesize": "demo", "ingest": "demo", "sample_training": "train_1"}


def _fields(cls: type[Settings], name: str | None):
    """(field, dotted source) of every value the class reads, nested groups' too."""
    for f in dataclasses.fields(cls):
        check = f.metadata["check"]
        source = cls._source(f, None if cls.GROUP is None else cls.GROUP.format(name=name), name)
        if check.kind == "group":
            for g in dataclasses.fields(check.settings):
                yield g, f"{source}.{g.name}"
        else:
            yield f, source


def _set(data: dict, dotted: str, value) -> None:
    *parents, last = dotted.split(".")
    for part in parents:
        data = data[part]
    data[last] = value


def _drop(data: dict, dotted: str) -> None:
    *parents, last = dotted.split(".")
    for part in parents:
        data = data[part]
    del data[last]


def _one_line(exc: pytest.ExceptionInfo, *parts: str) -> str:
    message = str(exc.value)
    assert "\n" not in message
    assert message.startswith(("params.yaml: ", "params.yaml has no "))
    for part in parts:
        assert part in message, f"{part!r} not in {message!r}"
    return message


CASES = [(stage, source) for stage in STAGES for _, source in _fields(settings_class(stage), ITEM.get(stage))]


def test_the_brief_example_reads_as_promised():
    with pytest.raises(ParamsError) as exc:
        settings(FitModel, method="least_sqares")
    assert str(exc.value) == (
        "params.yaml: fit_model.method = 'least_sqares': must be one of least_squares, nelder_mead"
    )


@pytest.mark.parametrize("stage, source", CASES)
def test_a_missing_key_is_named(stage, source):
    data = copy.deepcopy(PARAMS)
    _drop(data, source)
    with pytest.raises(ParamsError) as exc:
        settings_class(stage).from_dict(data, name=ITEM.get(stage))
    _one_line(exc, f"params.yaml has no {source}: add it")


@pytest.mark.parametrize("stage, source", CASES)
def test_a_value_of_the_wrong_type_is_named(stage, source):
    data = copy.deepcopy(PARAMS)
    _set(data, source, {"not": "a value"})
    with pytest.raises(ParamsError) as exc:
        settings_class(stage).from_dict(data, name=ITEM.get(stage))
    _one_line(exc, f"{source} = ", "must be")


def _groups(stage: str) -> list[str]:
    cls = settings_class(stage)
    name = ITEM.get(stage)
    groups = [] if cls.GROUP is None else [cls.GROUP.format(name=name)]
    groups += [cls._source(f, None, name) for f in dataclasses.fields(cls) if f.metadata["check"].kind == "group"]
    return groups


@pytest.mark.parametrize("stage, group", [(s, g) for s in STAGES for g in _groups(s)])
def test_an_unknown_key_is_named_with_the_keys_allowed(stage, group):
    data = copy.deepcopy(PARAMS)
    _set(data, f"{group}.serach", 0.45)
    with pytest.raises(ParamsError) as exc:
        settings_class(stage).from_dict(data, name=ITEM.get(stage))
    _one_line(exc, f"{group}.serach = 0.45: unknown key")


def test_an_unknown_key_near_a_known_one_is_suggested():
    data = copy.deepcopy(PARAMS)
    data["fit_model"]["serach"] = data["fit_model"].pop("search")
    with pytest.raises(ParamsError, match=r"fit_model\.serach = 0\.45: unknown key: did you mean search\?"):
        FitModel.from_dict(data)


@pytest.mark.parametrize(
    "cls_path, overrides, name, where",
    [
        ("orthobim.fitting:FitModel", {"search": -0.1}, "fit_model.search", "> 0"),
        ("orthobim.fitting:FitModel", {"max_iter": 0}, "fit_model.max_iter", ">= 1"),
        ("orthobim.fitting:FitModel", {"max_iter": 2.5}, "fit_model.max_iter", "whole number"),
        ("orthobim.fitting:FitModel", {"exterior_per_wall": "no"}, "fit_model.exterior_per_wall", "true or false"),
        ("orthobim.preprocess:Subsample", {"cell": 0}, "subsample.cell", "> 0"),
        ("orthobim.preprocess:Subsample", {"cell": "1e-3"}, "subsample.cell", "YAML reads 1e-3 as text"),
        ("orthobim.levels:SeparateLevels", {"max_verticality": 1.5}, "separate_levels.max_verticality", "<= 1"),
        ("orthobim.levels:SeparateLevels", {"segment_step": 0.5}, "separate_levels.segment_step", "must not exceed"),
        ("orthobim.features:ComputeFeatures", {"features": ["planarity", "curvature"]}, "compute_features.features",
         "'curvature' is unknown"),
        ("orthobim.classify:TrainClassifier", {"criterion": "gain"}, "train_classifier.criterion", "one of gini"),
        ("orthobim.classify:TrainClassifier", {"test_size": 1.0}, "train_classifier.test_size", "< 1"),
        ("orthobim.classify:TrainClassifier", {"max_depth": True}, "train_classifier.max_depth", "or null"),
        ("orthobim.spaces:ParseSpaces", {"wall_min_verticality": -0.1}, "parse_spaces.wall_min_verticality", ">= 0"),
        ("orthobim.footprints:ExtractFootprints", {"face_cover": 2}, "extract_footprints.face_cover", "<= 1"),
        ("orthobim.floorplan:PlaceFloorplan", {"seed": -1}, "seed", ">= 0"),
        ("orthobim.evaluate.settings:Evaluate", {"buffers": [0.05, -0.1]}, "evaluate.buffers", "> 0"),
        ("orthobim.evaluate.settings:Evaluate", {"match_angle_deg": 90.0}, "evaluate.match_angle_deg", "< 90"),
        ("orthobim.datasets:Ingest", {"labels": "s3dsi"}, "datasets.demo.labels", "one of none, s3dis"),
        ("orthobim.synth:Synthesize", {"scanner": {"angular_step": -1}}, "synthesize.scanner.angular_step", ">= 0.01"),
        ("orthobim.synth:Synthesize", {"layout": {"door_height": 3.0}}, "synthesize.layout.door_height",
         "below the lowest ceiling"),
        ("orthobim.synth:Synthesize", {"building": {"size": [10.0]}}, "synthesize.buildings.demo.size", "2 numbers"),
        ("orthobim.synth:Synthesize", {"building": {"scanner": {"range_noise": -0.01}}},
         "synthesize.buildings.demo.scanner.range_noise", ">= 0"),
        ("orthobim.synth:Synthesize", {"building": {"layout": {"open_plan": 1.5}}},
         "synthesize.buildings.demo.layout.open_plan", "<= 1"),
    ],
)
def test_a_value_out_of_range_or_not_among_the_choices_is_named(cls_path, overrides, name, where):
    module, cls_name = cls_path.split(":")
    cls = getattr(__import__(module, fromlist=[cls_name]), cls_name)
    with pytest.raises(ParamsError) as exc:
        settings(cls, "demo" if cls.GROUP is None or "{name}" in (cls.GROUP or "") else None, **overrides)
    _one_line(exc, f"{name} = ", where)


def test_overrides_are_fields_only():
    with pytest.raises(TypeError, match="FitModel has no setting serach"):
        settings(FitModel, serach=0.3)


def test_a_missing_group_is_named(tmp_path):
    data = copy.deepcopy(PARAMS)
    del data["classify_points"]
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(ParamsError, match=r"params.yaml has no classify_points: add it"):
        settings_class("classify_points").from_params(tmp_path / "params.yaml")


def test_settings_are_frozen_and_typed():
    fit = settings(FitModel)
    with pytest.raises(dataclasses.FrozenInstanceError):
        fit.search = 0.3
    assert isinstance(fit.xtol, float) and isinstance(fit.max_iter, int) and fit.exterior_thickness is None
    features = settings(settings_class("compute_features"))
    assert features.feature_names == PARAMS["compute_features"]["features"] + PARAMS["compute_features"]["extra_features"]


def test_no_setting_has_a_default():
    """params.yaml is the only place that holds the values."""
    for stage in STAGES:
        for cls in _classes(settings_class(stage)):
            for f in dataclasses.fields(cls):
                assert f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING, (
                    f"{cls.__name__}.{f.name} has a default"
                )


def test_every_field_has_a_documented_unit_or_kind():
    """Each settings class documents each of its fields (numpydoc ``name : type, unit``)."""
    for stage in STAGES:
        for f, _ in _fields(settings_class(stage), ITEM.get(stage)):
            owner = next(c for c in _classes(settings_class(stage)) if f in dataclasses.fields(c))
            doc = owner.__doc__ or ""
            assert re.search(rf"^    (\w+, )*{f.name}(, \w+)* : ", doc, re.M), f"{owner.__name__}.{f.name} is not documented"


def _classes(cls):
    yield cls
    for f in dataclasses.fields(cls):
        if f.metadata["check"].kind == "group":
            yield f.metadata["check"].settings


# --- the stage scripts, run as the pipeline runs them ---------------------------------------------


def _command(stage: str) -> list[str]:
    """The stage's dvc.yaml command for its first item, as an argument list."""
    body = DVC["stages"][stage].get("do", DVC["stages"][stage])
    cmd = body["cmd"].replace("${key}", ITEM.get(stage, "demo")).replace("${item}", ITEM.get(stage, "demo")).split()
    assert cmd[:2] == ["PYTHONPATH=src", "python"]
    return [sys.executable, str(ROOT / cmd[2]), *cmd[3:]]


def _break(stage: str, data: dict) -> str:
    """Spoil one of the stage's params; returns the dotted name the message must show."""
    cls = settings_class(stage)
    if stage == "fit_model":
        data["fit_model"]["method"] = "least_sqares"  # the typo of the issue
        return "fit_model.method = 'least_sqares'"
    groups = _groups(stage)
    if groups:
        _set(data, f"{groups[0]}.bogus", 1)
        return f"{groups[0]}.bogus = 1: unknown key"
    _, source = next(iter(_fields(cls, ITEM.get(stage))))
    _set(data, source, "x")
    return f"{source} = 'x'"


def _spoilt_params(tmp_path, stage: str) -> str:
    data = copy.deepcopy(PARAMS)
    expected = _break(stage, data)
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return expected


def test_the_fit_model_script_with_a_typo_says_one_line_and_exits_2(tmp_path):
    """As dvc runs it: a subprocess in a folder whose params.yaml has the issue's typo."""
    expected = _spoilt_params(tmp_path, "fit_model")
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))  # dvc.yaml's PYTHONPATH=src, seen from the project
    run = subprocess.run(_command("fit_model"), cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 2, run.stderr
    assert "Traceback" not in run.stderr
    assert run.stderr.splitlines() == [
        f"fit_model: error: params.yaml: {expected}: must be one of least_squares, nelder_mead"
    ]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["params.yaml"]  # nothing read, nothing written


def _load_stage(stage: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"stage_{stage}", ROOT / "stages" / f"{stage}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # a dataclass in the script looks its module up
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("stage", list(STAGES))
def test_every_stage_with_a_bad_param_says_one_line_and_exits_2(tmp_path, monkeypatch, capsys, stage):
    """Every script checks its params before any work (no input exists here), through run_stage."""
    expected = _spoilt_params(tmp_path, stage)
    monkeypatch.chdir(tmp_path)
    module = _load_stage(stage)
    assert module.run_stage(module.main, _command(stage)[2:]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and ": error: params.yaml: " in lines[0] and expected in lines[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["params.yaml"]
