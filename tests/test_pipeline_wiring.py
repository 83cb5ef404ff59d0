"""dvc.yaml, params.yaml and the stages' settings classes agree: each stage declares exactly the params it reads.

A stage that reads a value it does not declare would make DVC's cache lie (a sweep of that
value reruns nothing); one that declares a group it never reads reruns for nothing. A stage
reads its params only through its settings class (:data:`orthobim.registry.STAGES`), so the
class's fields are what it reads.
"""

from __future__ import annotations

import ast
import dataclasses
import re
from pathlib import Path

import pytest
import yaml

from orthobim.datasets import stage_definitions
from orthobim.registry import settings_class
from orthobim.synth import OVERRIDES
from orthobim.synth.params import BuildingParams

ROOT = Path(__file__).resolve().parents[1]
DVC = {"stages": stage_definitions(ROOT)}  # dvc.yaml and the template of every dataset's stages
PARAMS = yaml.safe_load((ROOT / "params.yaml").read_text())


def _stage_bodies():
    for name, stage in DVC["stages"].items():
        yield name, stage.get("do", stage)


def _script(body) -> Path:
    match = re.search(r"python (stages/\w+\.py)", body["cmd"])
    assert match, f"stage command does not run a stage script: {body['cmd']}"
    return ROOT / match.group(1)


def _normalise(name: str) -> str:
    return re.sub(r"\$\{(key|item)\}|\{[^}]*\}", "{}", name)


def _items(stage: str) -> list[str]:
    """The names a per-item stage runs for (its foreach list or mapping), or [None]."""
    foreach = DVC["stages"][stage].get("foreach")
    if foreach is None:
        return [None]
    node = PARAMS
    for part in foreach.strip("${}").split("."):
        node = node[part]
    return list(node)


def _group_fields(cls, name) -> list[tuple[str, type, str]]:
    """(params group, settings class, dotted source) of every group the class reads as a whole."""
    out = []
    if cls.GROUP is not None:
        out.append((cls.GROUP.format(name=name), cls))
    for f in dataclasses.fields(cls):
        check = f.metadata["check"]
        if check.kind == "group":
            out.append((check.param.format(name=name), check.settings))
    return out


def _lookup(dotted: str):
    node = PARAMS
    for part in dotted.split("."):
        assert isinstance(node, dict) and part in node, f"params.yaml has no {dotted}"
        node = node[part]
    return node


@pytest.mark.parametrize("stage", [name for name, _ in _stage_bodies()])
def test_stage_settings_class_declares_exactly_the_params_dvc_tracks(stage):
    """Its settings' params == the params.yaml keys of the groups it reads == dvc.yaml's params:."""
    cls = settings_class(stage)
    assert cls.__name__ == "".join(part.title() for part in stage.split("_")), "named after the stage, CamelCase"
    body = dict(_stage_bodies())[stage]
    declared = sorted(_normalise(p) for p in body.get("params", []))
    assert sorted(_normalise(p) for p in cls.dvc_params()) == declared
    for name in _items(stage):
        for group, reader in _group_fields(cls, name):
            keys = dict(_lookup(group))
            assert isinstance(keys, dict), f"{group} is not a group"
            if reader is BuildingParams:
                # a building may override some keys of the shared simulator groups for itself
                for key, shared in OVERRIDES.items():
                    own = keys.pop(key, {})
                    assert set(own) <= set(shared.group_keys()), f"{group}.{key}: {sorted(set(own) - set(shared.group_keys()))}"
            assert sorted(keys) == sorted(reader.group_keys()), f"{group}: params.yaml keys != {reader.__name__} fields"
        cls.from_params(ROOT / "params.yaml", name=name)  # and the project's values pass its checks


@pytest.mark.parametrize("stage", [name for name, _ in _stage_bodies()])
def test_stage_script_builds_its_settings_before_any_work(stage):
    """The script reads params only through its settings class, first thing after its arguments."""
    script = _script(dict(_stage_bodies())[stage])
    assert script.is_file(), f"{stage}: {script.relative_to(ROOT)} is missing"
    tree = ast.parse(script.read_text())
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call)]
    names = {getattr(n.func, "id", getattr(n.func, "attr", None)) for n in calls}
    assert not names & {"stage_params", "load_params"}, f"{script.name} reads params.yaml around its settings class"
    cls = settings_class(stage)
    main = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "main")
    first = [ast.unparse(n) for n in main.body[:2]]
    assert any(f"{cls.__name__}.from_params(" in line for line in first), f"{script.name}: main() starts {first}"


@pytest.mark.parametrize("stage", [name for name, _ in _stage_bodies()])
def test_stage_script_is_named_after_its_stage_and_holds_no_tuning_numbers(stage):
    script = _script(dict(_stage_bodies())[stage])
    assert script.stem == stage
    floats = [n.value for n in ast.walk(ast.parse(script.read_text())) if isinstance(n, ast.Constant) and isinstance(n.value, float)]
    assert floats == [], f"{script.name} holds numbers that belong in params.yaml: {floats}"


def test_declared_params_exist_in_params_yaml():
    for name, body in _stage_bodies():
        keys = DVC["stages"][name].get("foreach")
        for declared in body.get("params", []):
            for item in (PARAMS if "${" not in declared else _expand(keys, declared)):
                node = PARAMS
                for part in item.split("."):
                    assert isinstance(node, dict) and part in node, f"{name}: params.yaml has no {item}"
                    node = node[part]


def _expand(foreach, declared):
    group = foreach.strip("${}").split(".")
    node = PARAMS
    for part in group:
        node = node[part]
    values = node if isinstance(node, list) else list(node)
    return [declared.replace("${key}", v).replace("${item}", v) for v in values]


def test_every_synthetic_building_is_a_dataset_and_every_training_set_too():
    datasets = set(PARAMS["datasets"])
    assert set(PARAMS["synthesize"]["buildings"]) <= datasets
    assert set(PARAMS["sample_training"]["datasets"]) <= datasets
