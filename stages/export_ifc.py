"""Stage export_ifc: the fitted building model as an IFC4 LOD 200 file (paper section 3.4)."""

from __future__ import annotations

import argparse
import logging
import sys

from orthobim.errors import ModelError
from orthobim.ifc import ExportIfc, check_ids, check_model, ids_failures, validate_ifc, write_ifc
from orthobim.ifc_render import render_ifc_png
from orthobim.io import write_metrics
from orthobim.model import read_model
from orthobim.pipeline import run_stage

log = logging.getLogger("orthobim.export_ifc")


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("model", help="building model written by fit_model (JSON)")
    parser.add_argument("out_ifc", help="the IFC4 file to write")
    parser.add_argument("--name", required=True, help="dataset name; seeds every IFC GlobalId")
    parser.add_argument("--picture", help="also draw the written IFC file here (PNG), as ifcopenshell triangulates it")
    parser.add_argument("--ids", help="check the file against this IDS 1.0 file (what every model promises)")
    parser.add_argument("--ids-report", help="write the IDS check's summary here (JSON); needs --ids")
    args = parser.parse_args(argv)
    if args.ids_report and not args.ids:
        parser.error("--ids-report needs --ids (the IDS file to check against)")
    return args


def main(argv=None):
    args = parse_args(argv)
    settings = ExportIfc.from_params()
    model = check_model(read_model(args.model), name=args.model)  # refuses a model with no walls, naming the file
    counts = write_ifc(model, args.out_ifc, args.name, settings=settings)  # placed in the frame the model was fitted in
    log.info(
        "%s: %d storeys, %d walls (%d openings: %d doors, %d windows), %d slabs (floors and roof), %d ceilings, "
        "%d spaces, %d space boundaries",
        args.out_ifc, counts["storeys"], counts["walls"], counts["openings"], counts["doors"], counts["windows"],
        counts["slabs"], counts["coverings"], counts["spaces"], counts["boundaries"],
    )
    problems = validate_ifc(args.out_ifc)
    if problems:
        # The file is still written: a viewer can show it, and the messages say what to fix.
        log.warning("%s fails IFC4 validation (%d problems); first: %s", args.out_ifc, len(problems), problems[0])
    else:
        log.info("%s is valid IFC4 (schema and EXPRESS rules)", args.out_ifc)
    if args.picture:
        # drawn from the file, not the model: a void that did not cut its wall, or a door that
        # does not triangulate, shows in the picture as it would in a viewer
        drawn = render_ifc_png(args.out_ifc, args.picture, settings=settings.picture)
        log.info("%s: %s", args.picture, "; ".join(p["title"] for p in drawn["panels"]))
        if drawn["failed"]:
            log.warning("%s: ifcopenshell could not triangulate %d elements, missing from the picture: %s",
                        args.out_ifc, len(drawn["failed"]), ", ".join(drawn["failed"][:10]))
    if args.ids:
        report = check_ids(args.out_ifc, args.ids)
        if args.ids_report:
            write_metrics(args.ids_report, report)
        if report["passed"]:
            log.info("%s meets all %d specifications of %s", args.out_ifc, len(report["specifications"]), args.ids)
        else:
            message = (f"{args.out_ifc} breaks {report['failed']} of {len(report['specifications'])} specifications of "
                       f"{args.ids}: {ids_failures(report)}" + (f"; see {args.ids_report}" if args.ids_report else ""))
            if settings.on_ids_failure == "fail":
                raise ModelError(message + " (export_ifc.on_ids_failure: warn lets the stage go on)")
            log.warning("%s", message)


if __name__ == "__main__":
    sys.exit(run_stage(main))
