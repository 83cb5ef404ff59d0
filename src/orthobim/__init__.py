"""orthobim: indoor laser scans of Manhattan-world buildings to semantic, parametric IFC models.

The package is split by family of operation: ``io`` and ``schema`` for point tables,
``synth`` for the scanner simulator, and one module per method step (see the README).
"""

__version__ = "0.1.0"
