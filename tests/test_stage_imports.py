"""Each stage imports only the heavy libraries its work needs (issue 13: the fixed cost).

A dataset runs every stage once, each in a fresh Python, so a library a stage imports without
using it is paid on every dataset and every experiment of a sweep: scikit-learn takes over a
second to import here, open3d and ifcopenshell half a second or more, matplotlib and pandas
with pyarrow about half a second. :data:`MAY_IMPORT` is the one table of which stage may load
which of them, and why its work needs it; every stage's script, run with ``--help`` (all its
module-level imports, no work), must load none other.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The libraries checked: each costs a stage a noticeable share of a second to import. (In the
#: order the probe below imports them: the costliest, needed by fewest groups, early.)
HEAVY = ("pandas", "pyarrow", "open3d", "sklearn", "matplotlib", "ifcopenshell", "ifctester")

#: What reading or writing a point table (Parquet, orthobim.io) loads.
POINTS = {"pandas": "point tables are DataFrames", "pyarrow": "point tables are Parquet files"}

#: Stage -> the heavy libraries its work uses, and what for.
MAY_IMPORT: dict[str, dict[str, str]] = {
    "synthesize": {"open3d": "casts the scanner's rays (Embree)", "matplotlib": "draws scan_truth.png", **POINTS},
    "ingest": {**POINTS},
    "subsample": {**POINTS},
    "remove_noise": {"open3d": "radius search for links between components", **POINTS},
    "separate_levels": {"open3d": "normals of the points (features.local_geometry)", **POINTS},
    "compute_features": {"open3d": "neighbourhoods of the points (features.local_geometry)", **POINTS},
    # orthobim.classify imports scikit-learn at module level for the training beside the sampling;
    # this stage runs for the training datasets only, never for a user's scan
    "sample_training": {"sklearn": "its module, orthobim.classify, holds the training too", **POINTS},
    "train_classifier": {"sklearn": "fits the trees", "matplotlib": "draws the confusion matrix", **POINTS},
    "compare_classifiers": {"sklearn": "fits naive Bayes and the SVM", "matplotlib": "draws compare.png", **POINTS},
    "classify_points": {"sklearn": "the trees it loads are scikit-learn's", **POINTS},
    "parse_spaces": {"matplotlib": "draws spaces.png", **POINTS},  # DBSCAN: orthobim.cluster
    "extract_footprints": {**POINTS},
    "place_floorplan": {**POINTS},
    "fit_model": {"matplotlib": "draws plan.png", **POINTS},
    "detect_openings": {**POINTS},
    "label_points": {**POINTS},
    "export_ifc": {"ifcopenshell": "writes and validates the IFC", "ifctester": "checks it against the IDS",
                   "matplotlib": "draws model_3d.png"},
    "evaluate": {"matplotlib": "draws confusion.png", **POINTS},
    "baseline": {"open3d": "RANSAC planes", "matplotlib": "draws baseline_plan.png", **POINTS},
    "evaluate_baseline": {},
    "report": {},
}

# One Python for all stages: it imports what no check looks at (numpy, scipy, shapely, ...) once,
# then forks a tree of children, each importing one more heavy library than its parent (in
# HEAVY's order), down to one per set of libraries some stages may load; from each of those a
# grandchild per such stage runs its script with --help and reports what is in sys.modules.
# The allowed libraries are loaded already (the stage may load them; what they pull in, it pulls
# in too), so each stage pays only for its own modules, each library is imported a few times in
# all rather than once per stage, and the forks run side by side.
_PROBE = textwrap.dedent("""
    import importlib, json, os, runpy, sys
    heavy, groups, out = json.loads(sys.argv[1]), json.loads(sys.argv[2]), sys.argv[3]
    groups = {tuple(allowed): stages for allowed, stages in groups}
    for name in ("numpy", "yaml", "shapely", "networkx", "scipy.sparse.csgraph", "scipy.spatial",
                 "scipy.ndimage", "scipy.optimize", "orthobim.settings"):
        importlib.import_module(name)
    early = sorted({m.split(".")[0] for m in sys.modules} & set(heavy))
    if early:
        raise SystemExit(f"the probe itself loaded {early}: it can check nothing")

    def fork(body):
        pid = os.fork()
        if pid == 0:
            try:
                body()
            finally:
                os._exit(0)
        return pid

    def run(stage, script):
        sys.argv = [script, "--help"]
        os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
        try:
            runpy.run_path(script, run_name="__main__")
            code = None
        except SystemExit as exc:
            code = exc.code
        except BaseException as exc:
            code = repr(exc)
        loaded = sorted({m.split(".")[0] for m in sys.modules} & set(heavy))
        with open(os.path.join(out, stage + ".json"), "w") as f:
            json.dump({"exit": code, "loaded": loaded}, f)

    def node(loaded):
        pids = [fork(lambda s=s, p=p: run(s, p)) for s, p in groups.get(loaded, {}).items()]
        for lib in dict.fromkeys(k[len(loaded)] for k in groups if len(k) > len(loaded) and k[:len(loaded)] == loaded):
            pids.append(fork(lambda lib=lib: (importlib.import_module(lib), node(loaded + (lib,)))))
        for pid in pids:
            os.waitpid(pid, 0)

    node(())
""")


def stage_names() -> list[str]:
    return sorted(p.stem for p in (ROOT / "stages").glob("*.py"))


def help_imports(stages, tmp_path, scripts: dict[str, Path] | None = None) -> dict[str, dict]:
    """Stage -> ``{"exit": its --help exit code, "loaded": the HEAVY libraries in sys.modules}``.

    Each stage runs ``stages/STAGE.py``, or its path in ``scripts``.
    """
    scripts = scripts or {}
    groups: dict[tuple, dict[str, str]] = {}
    for stage in stages:
        script = scripts.get(stage, ROOT / "stages" / f"{stage}.py")
        allowed = tuple(lib for lib in HEAVY if lib in MAY_IMPORT.get(stage, {}))
        groups.setdefault(allowed, {})[stage] = str(script)
    run = subprocess.run(
        [sys.executable, "-c", _PROBE, json.dumps(HEAVY), json.dumps([[list(k), v] for k, v in groups.items()]),
         str(tmp_path)],
        cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT / "src"), "PYTHONDONTWRITEBYTECODE": "1"},
        capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return {s: json.loads((tmp_path / f"{s}.json").read_text()) for s in stages if (tmp_path / f"{s}.json").is_file()}


def test_every_stage_has_a_row_in_the_table():
    assert sorted(MAY_IMPORT) == stage_names()
    assert all(set(allowed) <= set(HEAVY) for allowed in MAY_IMPORT.values())


def test_no_stage_imports_a_heavy_library_its_work_does_not_use(tmp_path):
    stages = stage_names()
    found = help_imports(stages, tmp_path)
    assert sorted(found) == stages, "a stage's probe died before it reported"
    assert {s: r["exit"] for s, r in found.items() if r["exit"] != 0} == {}
    unneeded = {s: sorted(set(r["loaded"]) - set(MAY_IMPORT[s])) for s, r in found.items()}
    assert {s: libs for s, libs in unneeded.items() if libs} == {}
    # the JSON-only stages load neither pandas nor pyarrow (orthobim.io imports them where it
    # reads or writes a table), and the lightest stages none at all
    assert not {"pandas", "pyarrow"} & set(found["export_ifc"]["loaded"])
    assert found["evaluate_baseline"]["loaded"] == [] and found["report"]["loaded"] == []


def test_the_probe_sees_a_library_a_stage_loads(tmp_path, monkeypatch):
    """The check can fail: a stage that imports scikit-learn at module level is caught."""
    fake = tmp_path / "fake_stage.py"
    fake.write_text("import argparse\nimport sklearn.tree\nargparse.ArgumentParser().parse_args()\n")
    monkeypatch.setitem(MAY_IMPORT, "fake_stage", {})
    found = help_imports(["fake_stage", "report"], tmp_path, scripts={"fake_stage": fake})
    # scikit-learn (1.9) loads pandas and pyarrow too
    assert found["fake_stage"] == {"exit": 0, "loaded": ["pandas", "pyarrow", "sklearn"]}
    assert found["report"] == {"exit": 0, "loaded": []}
