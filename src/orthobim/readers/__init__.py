"""Readers of scans in users' formats: one file, or a dataset folder, to the canonical point table.

:func:`read_scan` reads one file, dispatching on its suffix (case-insensitive, see
:data:`SCAN_SUFFIXES`); :func:`read_scan_dir` reads every scan file of a dataset folder
``data/raw/NAME/``; :func:`ingest` does the same and also returns the report the ``ingest``
stage writes. All three return the point table of :mod:`orthobim.schema`: ``x, y, z`` float64
metres, and ``intensity``, ``red, green, blue``, ``gt_class`` where the file has them.

What every reader does the same way:

* Field names are lower-cased and sanitised; intensity and colour fields are found under their
  usual names and become ``intensity`` (float32) and ``red, green, blue`` (uint8); any other
  numeric field is kept, renamed ``src_<name>`` if the pipeline predicts a column of that
  name (:mod:`~orthobim.readers.fields`).
* Coordinates stay float64 from the file to the table; ``unit_scale`` multiplies them.
  Points with a NaN or infinite coordinate are dropped and their count logged at WARNING.
  Coordinates no building scan has (beyond :data:`MAX_COORDINATE`, or spanning more than
  :data:`MAX_EXTENT`) are refused (:mod:`~orthobim.readers.coordinates`).
* ``labels="s3dis"`` maps the S3DIS class ids of a ``class`` (or ``label``, ``classification``,
  and for LAS the point classification) field into ``gt_class`` with :data:`S3DIS_TO_CLASS`;
  the raw ids stay as ``src_class`` (:mod:`~orthobim.readers.labels`); ``labels="navvis"`` reads
  object instances from it, 0 as structure (wall, ceiling or floor) and the objects as clutter.
* Every failure is an :class:`~orthobim.errors.OrthobimError` whose one-line message names the
  file, what is wrong and what to do; third-party exceptions are wrapped, never passed on.

Modules: :mod:`~orthobim.readers.scans` (the functions above),
:mod:`~orthobim.readers.formats` (suffix to reader), one module per format family
(:mod:`~orthobim.readers.ply`, ``pcd``, ``las``, ``e57``, ``text`` for XYZ/TXT/CSV/PTS,
``parquet``), and what they share: ``fields``, ``coordinates``, ``labels``, ``failures``.
"""

from orthobim.readers.coordinates import MAX_COORDINATE, MAX_EXTENT
from orthobim.readers.formats import SCAN_SUFFIXES, TEXT_SUFFIXES
from orthobim.readers.labels import LABEL_FIELDS, LABEL_SCHEMES, S3DIS_CLASSES, S3DIS_TO_CLASS, navvis_to_class, s3dis_to_class
from orthobim.readers.scans import ingest, read_scan, read_scan_dir, scan_files

__all__ = [
    "LABEL_FIELDS",
    "LABEL_SCHEMES",
    "MAX_COORDINATE",
    "MAX_EXTENT",
    "S3DIS_CLASSES",
    "S3DIS_TO_CLASS",
    "SCAN_SUFFIXES",
    "TEXT_SUFFIXES",
    "ingest",
    "navvis_to_class",
    "read_scan",
    "read_scan_dir",
    "s3dis_to_class",
    "scan_files",
]
