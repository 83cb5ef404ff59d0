"""The ``orthobim`` command: add a scan, make a synthetic one, convert, inspect, report.

The pipeline itself runs with ``dvc repro``; this command covers what comes before and beside
it. Every subcommand has ``--help``. Expected failures print one line and exit with code 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from orthobim import __version__
from orthobim.errors import DatasetError, OrthobimError
from orthobim.pipeline import setup_logging
from orthobim.readers.labels import LABEL_SCHEMES

LABELS_HELP = "ground truth in the scan: s3dis class ids, or navvis object instances (0 structure, above 0 clutter)"


def _cmd_add(args: argparse.Namespace) -> None:
    from orthobim.datasets import add_dataset, stage_address

    added = add_dataset(
        args.path, args.name, root=args.project, labels=args.labels, unit_scale=args.unit_scale, force=args.force
    )
    print(f"added dataset {added.name}: {added.n_points:,} points in {added.raw_dir}/")
    print(f"build it with:   dvc repro   (or, this one only: dvc repro report@{added.name}; its IFC alone: "
          f"dvc repro {stage_address('export_ifc', added.name, args.project)})")
    print(f"then commit:     git add {' '.join(added.to_commit)}")


def _cmd_remove(args: argparse.Namespace) -> None:
    from orthobim.datasets import remove_dataset

    removed = remove_dataset(args.name, root=args.project)
    print(f"removed dataset {removed.name}: its params entries" + "".join(f", {p}" for p in removed.removed))
    print(f"then commit:     git add -A {' '.join(removed.to_commit)}")


def _cmd_synth(args: argparse.Namespace) -> None:
    from orthobim.synth import Synthesize, synthesize, write_scene

    changes = {
        "seed": args.seed,
        "storeys": args.storeys,
        "rooms": args.rooms,
        "size": args.size,
        "rotation": args.rotation,
        "offset": args.offset,
    }
    building = {k: v for k, v in changes.items() if v is not None}  # the rest as in params.yaml
    settings = Synthesize.from_params(Path(args.params), name=args.building, building=building)
    scene = synthesize(settings=settings)
    write_scene(scene, args.out, preview=args.preview)
    print(f"wrote {len(scene.points):,} points and the reference model to {args.out}/")


def _cmd_ingest(args: argparse.Namespace) -> None:
    from orthobim.io import write_points
    from orthobim.readers import read_scan, read_scan_dir

    source = Path(args.scan)
    reader = read_scan_dir if source.is_dir() else read_scan
    points = reader(source, unit_scale=args.unit_scale, labels=args.labels)
    write_points(args.out, points)
    print(f"wrote {len(points):,} points ({', '.join(points.columns)}) to {args.out}")


def _cmd_info(args: argparse.Namespace) -> None:
    from orthobim.readers import read_scan
    from orthobim.schema import CLASS_NAMES

    points = read_scan(Path(args.file))
    xyz = points[["x", "y", "z"]].to_numpy()
    lo, hi = xyz.min(axis=0), xyz.max(axis=0)
    print(f"{args.file}: {len(points):,} points")
    print(f"  columns: {', '.join(points.columns)}")
    print(f"  min:     {lo[0]:.3f} {lo[1]:.3f} {lo[2]:.3f}")
    print(f"  max:     {hi[0]:.3f} {hi[1]:.3f} {hi[2]:.3f}")
    print(f"  extent:  {hi[0] - lo[0]:.2f} x {hi[1] - lo[1]:.2f} x {hi[2] - lo[2]:.2f} m")
    for column in ("gt_class", "class"):
        if column in points:
            counts = points[column].value_counts().sort_index()
            text = ", ".join(f"{CLASS_NAMES.get(int(k), k)} {v:,}" for k, v in counts.items())
            print(f"  {column}: {text}")


def _cmd_datasets(args: argparse.Namespace) -> None:
    from orthobim.datasets import list_datasets
    from orthobim.pipeline import load_params

    for name, settings in list_datasets(load_params(Path(args.project) / "params.yaml")).items():
        kind = "synthetic" if settings.pop("synthetic") else "scan"
        extra = ", ".join(f"{k}={v}" for k, v in settings.items())
        print(f"{name:20s} {kind:10s} {extra}")


def _cmd_report(args: argparse.Namespace) -> None:
    from orthobim.pipeline import TIMES_DIR
    from orthobim.report import ReportInputs, write_report

    project = Path(args.project)
    baseline = Path(args.baseline) if args.baseline else project / "metrics" / args.name / "baseline_scores.json"
    sweeps = Path(args.sweeps) if args.sweeps else project / "metrics" / "sweeps"
    inputs = ReportInputs.for_dataset(
        args.name, project,
        baseline=baseline if (args.baseline or baseline.is_file()) else None,  # a named file that is missing says so
        sweeps=sweeps if (args.sweeps or sweeps.is_dir()) else None,
        times=None if args.no_times else project / TIMES_DIR,
    )
    if not inputs.metrics.is_dir():
        raise DatasetError(f"{inputs.metrics} does not exist: is {args.name!r} a dataset (orthobim datasets), and built (dvc repro)?")
    out = Path(args.out) if args.out else project / "reports" / f"{args.name}.html"
    write_report(out, inputs)
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB): open it in a browser, no network needed")


def _cmd_sweep(args: argparse.Namespace) -> None:
    import json

    from orthobim.pipeline import load_params
    from orthobim.sweep_plots import plot_sweep
    from orthobim.sweeps import (
        collect, exp_show, finish_times, get_study, git_reader, queue_commands, run_seconds, run_study, stages_run,
        write_table,
    )

    study = get_study(args.study)
    project = Path(args.project)
    params = load_params(project / "params.yaml")
    values = None
    if args.values:
        values = [tuple(float(v) if "." in v else int(v) for v in item.split(",")) for item in args.values]
    out = project / args.out
    runs_file = out / f"{study.name}.runs.json"
    if args.dry_run:
        for cmd in queue_commands(study, params, dataset=args.dataset, values=values, jobs=args.jobs):
            print(" ".join(cmd))
        return
    if not args.collect:
        runs = run_study(study, params, cwd=project, dataset=args.dataset, values=values, jobs=args.jobs)
        known = json.loads(runs_file.read_text()) if runs_file.exists() else {}
        known.update(runs)
        out.mkdir(parents=True, exist_ok=True)
        runs_file.write_text(json.dumps(known, indent=1, sort_keys=True) + "\n")
    runs = json.loads(runs_file.read_text()) if runs_file.exists() else {}
    shown = exp_show(project, commits=args.num)
    rows = collect(study, shown, git_reader(project), dataset=args.dataset)
    finished = finish_times(shown)
    for row in rows:
        run = runs.get(row["experiment"], {})
        row["seconds"] = run_seconds(row["timestamp"], finished) if row["experiment"] != "(commit)" else None
        if row["experiment"] != "(commit)":  # an interrupted call's experiments: their queue logs
            row["ran"] = " ".join(run["ran"] if "ran" in run else stages_run(row["experiment"], project))
    table = write_table(study, rows, out / f"{study.name}.csv")
    plot_sweep(study, rows, out / f"{study.name}.png", dataset=args.dataset)
    print(f"wrote {table} and {study.name}.png: {len(rows)} of {len(study.points())} points")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="orthobim",
        description="Indoor laser scans of Manhattan-world buildings to semantic, parametric IFC models. "
        "The pipeline runs with `dvc repro`; these commands prepare its inputs.",
    )
    parser.add_argument("--version", action="version", version=f"orthobim {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser(
        "add",
        help="add your own scan as a dataset (copied to data/raw/NAME, tracked with DVC, registered in params.yaml)",
        description="Add a scan file or folder as dataset NAME; then `dvc repro` builds it.",
    )
    p.add_argument("path", help="scan file (.ply .pcd .las .laz .e57 .xyz .txt .csv .pts .parquet) or folder")
    p.add_argument("--name", required=True, help="dataset name: lower case, digits, '_' and '-'")
    p.add_argument("--labels", default="none", choices=LABEL_SCHEMES, help=LABELS_HELP)
    p.add_argument("--unit-scale", type=float, default=1.0, help="factor to metres (0.001 for mm, 0.3048 for ft)")
    p.add_argument("--force", action="store_true", help="replace an existing dataset of the same name")
    p.add_argument("--project", default=".", help="project folder (default: the current one)")
    p.set_defaults(func=_cmd_add)

    p = sub.add_parser(
        "remove",
        help="take a dataset out of the project (its params entries, pipeline, products and scan copy)",
        description="Remove dataset NAME as `orthobim add` put it in: its params.yaml entries, pipelines/NAME/, "
        "its products and the copy of its scan with its .dvc file. The scan it was copied from and the DVC cache stay.",
    )
    p.add_argument("name", help="the dataset (orthobim datasets lists them)")
    p.add_argument("--project", default=".", help="project folder (default: the current one)")
    p.set_defaults(func=_cmd_remove)

    p = sub.add_parser(
        "synth",
        help="simulate a laser scan of a synthetic building, with ground truth",
        description="Make a synthetic building from params.yaml's synthesize group and scan it; "
        "options override the named building's settings.",
    )
    p.add_argument("out", help="output folder (scan.parquet, reference.json, reference.geojson)")
    p.add_argument("--building", default="demo", help="building in params.yaml synthesize.buildings to start from")
    p.add_argument("--seed", type=int, help="layout and scan seed")
    p.add_argument("--storeys", type=int, help="number of storeys")
    p.add_argument("--rooms", type=int, help="rooms per storey (approximate)")
    p.add_argument("--size", type=float, nargs=2, metavar=("W", "D"), help="building size in metres")
    p.add_argument("--rotation", type=float, help="rotation about z in degrees")
    p.add_argument("--offset", type=float, nargs=3, metavar=("X", "Y", "Z"), help="coordinate offset in metres")
    p.add_argument("--preview", help="also write a top-down PNG of the scan and the reference walls")
    p.add_argument("--params", default="params.yaml", help="params file (default: params.yaml)")
    p.set_defaults(func=_cmd_synth)

    p = sub.add_parser(
        "ingest",
        help="convert a scan to the canonical Parquet point table",
        description="Read a scan in any supported format and write the canonical point table.",
    )
    p.add_argument("scan", help="scan file or folder")
    p.add_argument("out", help="output .parquet")
    p.add_argument("--labels", default="none", choices=LABEL_SCHEMES, help=LABELS_HELP)
    p.add_argument("--unit-scale", type=float, default=1.0, help="factor to metres")
    p.set_defaults(func=_cmd_ingest)

    p = sub.add_parser("info", help="summarise a scan or point table", description="Print counts, columns and extent.")
    p.add_argument("file", help="scan file or point table")
    p.set_defaults(func=_cmd_info)

    p = sub.add_parser(
        "report",
        help="write one self-contained HTML page of a dataset's run (pictures embedded, works offline)",
        description="Write the report page of dataset NAME from its metrics and pictures, with the stage times "
        "of the last dvc repro, the [32] baseline (metrics/NAME/baseline_scores.json) and the sweeps (metrics/sweeps/) "
        "where they exist. `dvc repro report@NAME` writes the cached page, without times, to data/NAME/report.html.",
    )
    p.add_argument("name", help="the dataset (as in params.yaml datasets)")
    p.add_argument("--out", help="the page to write (default: reports/NAME.html)")
    p.add_argument("--baseline", help="the baseline's scores (default: metrics/NAME/baseline_scores.json if there)")
    p.add_argument("--sweeps", help="a folder of sweep PNG and CSV files (default: metrics/sweeps if there)")
    p.add_argument("--no-times", action="store_true", help="leave the stage times out (the page's bytes then repeat)")
    p.add_argument("--project", default=".", help="project folder (default: the current one)")
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser("datasets", help="list the datasets in params.yaml", description="List the datasets.")
    p.add_argument("--project", default=".", help="project folder (default: the current one)")
    p.set_defaults(func=_cmd_datasets)

    p = sub.add_parser(
        "sweep",
        help="run one of the paper's sensitivity studies as queued DVC experiments, then tabulate and plot it",
        description="Queue the study's experiments (dvc exp run --queue TARGET -S ...), run them "
        "(dvc queue start), wait, and write metrics/sweeps/STUDY.csv and STUDY.png. Studies: "
        "depth (Fig. 25), radius (Fig. 26), spaces (Fig. 27), grid (Fig. 28).",
    )
    p.add_argument("study", choices=("depth", "radius", "spaces", "grid"), help="the study (orthobim.sweeps.STUDIES)")
    p.add_argument("--dataset", default="demo", help="dataset scored by the per-dataset studies (default: demo)")
    p.add_argument("--values", nargs="+", metavar="V[,V]",
                   help="run only these points (comma-separated for the two-parameter study), e.g. 0.25,0.35")
    p.add_argument("-j", "--jobs", type=int, default=1, help="queue workers (default 1: one experiment at a time)")
    p.add_argument("--dry-run", action="store_true", help="print the dvc commands only")
    p.add_argument("--collect", action="store_true", help="only tabulate and plot the experiments already run")
    p.add_argument("-n", "--num", type=int, default=1,
                   help="collect the experiments of the last NUM commits (dvc exp show -n; default 1, the last)")
    p.add_argument("--out", default="metrics/sweeps", help="folder of the table and picture (default: metrics/sweeps)")
    p.add_argument("--project", default=".", help="project folder (default: the current one)")
    p.set_defaults(func=_cmd_sweep)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    setup_logging(args.verbose)
    try:
        args.func(args)
    except OrthobimError as exc:
        print(f"orthobim: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
