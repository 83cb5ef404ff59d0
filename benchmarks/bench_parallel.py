"""Benchmark: a building's storeys parsed in the process and on a local Dask cluster, timed and compared.

    python benchmarks/bench_parallel.py [--dataset demo] [--workers 2] [--repeat 2]
                                        [--out metrics/bench/parallel.json]

Reads the dataset's classified points (data/NAME/classified.parquet, from `dvc repro
classify_points@NAME`) and runs the parse_spaces stage's work on them, with params.yaml's
settings, twice per round: with ``parallel.scheduler: none`` (one storey after the other, in
this process) and on a local cluster of ``--workers`` worker processes (``scheduler: local``,
``min_points: 0``; the cluster's start is in its time, as a stage pays it). Each run's spaces are
written to Parquet and its graph to JSON, and the bytes are compared: the issue asks for the same
bytes with and without the cluster. The best time of ``--repeat`` rounds is kept (a shared
machine's other work only adds time). Writes the times, the speed-up and the comparison to
``--out``; exits 1 if the bytes differ.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from orthobim.io import read_points, write_json, write_points
from orthobim.spaces import ParseSpaces, graph_to_json, parse_spaces

ROOT = Path(__file__).resolve().parents[1]


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def run_once(points, settings: ParseSpaces, work: Path, tag: str) -> dict:
    start, cpu = time.perf_counter(), time.process_time()
    spaces, graph = parse_spaces(points, settings=settings)
    seconds, cpu_seconds = time.perf_counter() - start, time.process_time() - cpu
    write_points(work / f"{tag}.parquet", spaces)
    write_json(work / f"{tag}.json", graph_to_json(graph))
    return {
        "seconds": round(seconds, 2), "cpu_seconds_here": round(cpu_seconds, 2),
        "spaces": graph.number_of_nodes(),
        "points_digest": _digest(work / f"{tag}.parquet"), "graph_digest": _digest(work / f"{tag}.json"),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default="demo")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--out", default=str(ROOT / "metrics/bench/parallel.json"))
    args = parser.parse_args(argv)

    os.chdir(ROOT)  # params.yaml and data/ of this checkout
    points = read_points(ROOT / "data" / args.dataset / "classified.parquet", required=("x", "y", "z", "class", "storey"))
    storeys = sorted(int(s) for s in points["storey"].unique() if s >= 0)
    base = ParseSpaces.from_params()
    modes = {
        "process": ParseSpaces.from_params(parallel={"scheduler": "none"}),
        "local_cluster": ParseSpaces.from_params(parallel={"scheduler": "local", "workers": args.workers, "min_points": 0}),
    }
    best: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for round_ in range(args.repeat):
            for mode, settings in modes.items():
                result = run_once(points, settings, Path(tmp), mode)
                print(f"round {round_ + 1}, {mode}: {result['seconds']:.1f} s, {result['spaces']} spaces", flush=True)
                if mode not in best or result["seconds"] < best[mode]["seconds"]:
                    best[mode] = result
    same = all(best["process"][k] == best["local_cluster"][k] for k in ("points_digest", "graph_digest"))
    report = {
        "dataset": args.dataset,
        "points": int(len(points)),
        "storeys": len(storeys),
        "workers": args.workers,
        "cores": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "repeat": args.repeat,
        "params_parallel": {"scheduler": base.parallel.scheduler, "workers": base.parallel.workers,
                            "min_points": base.parallel.min_points},
        "runs": best,
        "speed_up": round(best["process"]["seconds"] / best["local_cluster"]["seconds"], 2),
        "same_bytes": same,
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {out}: speed-up {report['speed_up']}x with {args.workers} workers on {len(storeys)} storeys; "
          f"same bytes: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
