"""The project's expected failures: each message says what is wrong and what to do.

Library code raises these; stage scripts and the ``orthobim`` command turn them into one
line on stderr and a non-zero exit, without a traceback.
"""


class OrthobimError(Exception):
    """An expected failure whose message tells the user the fix."""


class ScanReadError(OrthobimError):
    """A scan file is missing, unreadable, corrupt, truncated or of an unknown format."""


class SchemaError(OrthobimError):
    """A point table lacks a required column or holds one of the wrong type."""


class EmptyInputError(OrthobimError):
    """An input holds no usable points (or too few for the step asked of it)."""


class ParamsError(OrthobimError):
    """params.yaml lacks a value, or holds one out of range or of the wrong type."""


class DatasetError(OrthobimError):
    """A dataset name is unknown, already taken, or not a valid name."""


class ModelError(OrthobimError):
    """A building model lacks a key, or holds a value of the wrong shape or type."""
