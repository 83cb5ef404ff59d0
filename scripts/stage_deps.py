"""Each dvc.yaml stage's code deps, computed from what its script imports.

A stage runs its script and every project module that script imports, directly or through
other modules, at module level or inside a function. If one of those files is missing from the
stage's ``deps``, a fix in it leaves stale outputs that ``dvc repro`` calls up to date; if the
stage lists a file it never runs, a change there reruns it for nothing. So the code deps are not
written by hand: this script derives them and writes them into dvc.yaml and into the template
of every dataset's stages (pipelines/dataset.yaml), writes that template out as each dataset's
pipelines/NAME/dvc.yaml, and a test fails when the files and the derivation disagree.

    python scripts/stage_deps.py           # rewrite the code deps (comments and data deps kept), the pipelines
    python scripts/stage_deps.py --check   # exit 1 and list the differences if a file is out of date

Code deps are the stage script and single ``.py`` files under ``src/``, never folders: a folder
dep would also hash the ``__pycache__`` beside the modules, which differs on every machine.
"""

from __future__ import annotations

import argparse
import ast
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "orthobim"
SRC = Path("src")
SCRIPT = re.compile(r"\bpython (stages/\w+\.py)\b")


def module_file(name: str, root: Path = ROOT) -> Path | None:
    """The project file (relative to ``root``) that module ``name`` is, or None if it is not ours."""
    if name != PACKAGE and not name.startswith(PACKAGE + "."):
        return None
    base = SRC.joinpath(*name.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if (root / candidate).is_file():
            return candidate
    return None


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imported_names(path: Path, root: Path) -> set[str]:
    """Every module name an import statement anywhere in ``path`` may load (absolute)."""
    tree = ast.parse((root / path).read_text(encoding="utf-8"), filename=str(path))
    package = _module_name(path) if path.is_relative_to(SRC) else ""
    if package and path.name != "__init__.py":
        package = package.rpartition(".")[0]
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            names.add(module)
            # `from orthobim.evaluate import model` loads the submodule orthobim.evaluate.model
            names.update(f"{module}.{alias.name}" for alias in node.names)
    return names


def code_closure(script: str | Path, root: Path = ROOT) -> list[str]:
    """The script and every project module it runs, as sorted paths relative to ``root``.

    Importing ``a.b.c`` runs the ``__init__.py`` of ``a`` and ``a.b`` too, so they are included.
    """
    start = Path(script)
    seen: set[Path] = set()
    todo = [start]
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        for name in _imported_names(path, root):
            parts = name.split(".")
            for i in range(1, len(parts) + 1):
                found = module_file(".".join(parts[:i]), root)
                if found is not None and found not in seen:
                    todo.append(found)
    seen.discard(start)
    return [str(start)] + sorted(str(p) for p in seen)


def is_code(dep: str) -> bool:
    """Whether a dvc.yaml dep is project code (a stage script or anything under src/)."""
    return dep.startswith(("stages/", "src/"))


def stage_script(cmd: str) -> str:
    match = SCRIPT.search(" ".join(str(cmd).split()))
    if not match:
        raise ValueError(f"stage command runs no stage script: {cmd}")
    return match.group(1)


def expected_deps(dvc: dict, root: Path = ROOT) -> dict[str, list[str]]:
    """Stage name -> its code deps as derived from imports."""
    return {name: code_closure(stage_script(stage.get("do", stage)["cmd"]), root) for name, stage in dvc["stages"].items()}


def declared_deps(dvc: dict) -> dict[str, list[str]]:
    """Stage name -> the code deps dvc.yaml lists."""
    return {name: [str(d) for d in stage.get("do", stage).get("deps", []) if is_code(str(d))] for name, stage in dvc["stages"].items()}


def differences(dvc: dict, root: Path = ROOT) -> list[str]:
    """One line per stage whose code deps in dvc.yaml differ from its imports."""
    out = []
    declared = declared_deps(dvc)
    for name, want in expected_deps(dvc, root).items():
        have = declared[name]
        missing = sorted(set(want) - set(have))
        extra = sorted(set(have) - set(want))
        if missing or extra:
            out.append(f"{name}: missing {missing or 'nothing'}, not run {extra or 'nothing'}")
        elif have != want:
            out.append(f"{name}: code deps out of order (script first, then modules sorted)")
    return out


def _yaml():
    from ruamel.yaml import YAML

    yaml = YAML()
    yaml.preserve_quotes = True
    yaml.width = 4096
    yaml.indent(mapping=2, sequence=4, offset=2)
    return yaml


def rewrite(path: Path, root: Path = ROOT) -> bool:
    """Put the derived code deps into dvc.yaml at ``path``, before its data deps; True if it changed."""
    yaml = _yaml()
    text = path.read_text(encoding="utf-8")
    dvc = yaml.load(text)
    for name, want in expected_deps(dvc, root).items():
        body = dvc["stages"][name].get("do", dvc["stages"][name])
        deps = body["deps"]
        data = [d for d in deps if not is_code(str(d))]
        deps.clear()
        deps.extend(want + data)
    from io import StringIO

    out = StringIO()
    yaml.dump(dvc, out)
    if out.getvalue() == text:
        return False
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(out.getvalue(), encoding="utf-8")
    tmp.replace(path)
    return True


#: The files whose stages' code deps this script writes.
STAGE_FILES = ("dvc.yaml", "pipelines/dataset.yaml")


def _datasets(root: Path) -> list[str]:
    import yaml

    return list((yaml.safe_load((root / "params.yaml").read_text(encoding="utf-8")) or {}).get("datasets") or {})


def stale_pipelines(root: Path = ROOT) -> list[str]:
    """One line per dataset whose pipelines/NAME/dvc.yaml is missing or differs from the template's
    rendering, and per such file of a dataset params.yaml no longer lists."""
    from orthobim.datasets import PIPELINE_FILE, pipeline_text

    names = _datasets(root)
    out = []
    for name in names:
        path = root / PIPELINE_FILE.format(name=name)
        if not path.is_file() or path.read_text(encoding="utf-8") != pipeline_text(name, root):
            out.append(f"{path.relative_to(root)}: not what {STAGE_FILES[1]} gives for {name}")
    for path in sorted(root.glob(PIPELINE_FILE.format(name="*"))):
        if path.parent.name not in names:
            out.append(f"{path.relative_to(root)}: no dataset {path.parent.name} in params.yaml (remove the folder)")
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only report differences; exit 1 if there are any")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT / SRC))
    from orthobim.datasets import write_pipeline

    if args.check:
        diff = [f"{name}: {line}" for name in STAGE_FILES
                for line in differences(_yaml().load((ROOT / name).read_text(encoding="utf-8")))]
        diff += stale_pipelines()
        for line in diff:
            print(line)
        return 1 if diff else 0
    for name in STAGE_FILES:
        print(f"{name}: {'code deps rewritten' if rewrite(ROOT / name) else 'already up to date'}")
    for dataset in _datasets(ROOT):
        write_pipeline(dataset, ROOT)
    for line in stale_pipelines():
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
