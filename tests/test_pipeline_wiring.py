"""dvc.yaml and the stage scripts agree: each stage declares exactly the params it reads.

A stage that reads a value it does not declare would make DVC's cache lie (a sweep of that
value reruns nothing); one that declares a group it never reads reruns for nothing.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
DVC = yaml.safe_load((ROOT / "dvc.yaml").read_text())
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


def _params_read(script: Path) -> set[str]:
    tree = ast.parse(script.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", getattr(node.func, "attr", None)) == "stage_params":
            arg = node.args[0]
            if isinstance(arg, ast.Constant):
                names.add(arg.value)
            elif isinstance(arg, ast.JoinedStr):
                names.add("".join(v.value if isinstance(v, ast.Constant) else "{}" for v in arg.values))
            else:
                pytest.fail(f"{script.name}: stage_params needs a literal name to be checked")
    return {_normalise(n) for n in names}


@pytest.mark.parametrize("stage", [name for name, _ in _stage_bodies()])
def test_stage_declares_exactly_the_params_it_reads(stage):
    body = dict(_stage_bodies())[stage]
    script = _script(body)
    assert script.is_file(), f"{stage}: {script.relative_to(ROOT)} is missing"
    declared = {_normalise(p) for p in body.get("params", [])}
    assert _params_read(script) == declared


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
