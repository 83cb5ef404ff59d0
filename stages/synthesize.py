"""Stage synthesize: a simulated terrestrial laser scan of a synthetic building, with ground truth.

    python stages/synthesize.py --name NAME --out DIR --preview PNG

Reads params ``synthesize.layout``, ``synthesize.scanner`` and ``synthesize.buildings.NAME``
and writes, in DIR (made afresh: nothing stale survives), ``scan.parquet`` (the point table
with ``intensity`` and ``gt_class``, ``gt_space``, ``gt_storey``), ``reference.json`` (the
reference model) and ``reference.geojson`` (its walls and spaces), and the ground-truth
picture PNG.
"""

from __future__ import annotations

import argparse
import sys

from orthobim.pipeline import run_stage
from orthobim.synth import Synthesize, synthesize, write_scene


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--name", required=True, help="building name; its params are synthesize.buildings.NAME")
    parser.add_argument("--out", required=True, help="folder to write (replaced as a whole), e.g. data/raw/NAME")
    parser.add_argument("--preview", required=True, help="ground-truth picture to write (PNG)")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    settings = Synthesize.from_params(name=args.name)
    write_scene(synthesize(settings=settings), args.out, preview=args.preview)


if __name__ == "__main__":
    sys.exit(run_stage(main))
